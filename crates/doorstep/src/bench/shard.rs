//! One slice of a run's episodes, for campaigns spread over many machines.
//!
//! `--shard K/N` counts from 1, as people and Slurm's `--array=1-N` do: the
//! slices of `--shard 4` are `1/4`, `2/4`, `3/4` and `4/4`. Slice `K` takes
//! the episodes whose index in the run's list leaves `K - 1` over when
//! divided by `N` (interleaved, not cut in blocks), so every slice holds
//! about as many houses, targets and starts as every other, and all the
//! methods of one episode fly in the same slice.
//!
//! ```
//! use doorstep::bench::shard::Shard;
//! let s: Shard = "2/3".parse().unwrap();
//! let mine: Vec<usize> = (0..8).filter(|&i| s.takes(i)).collect();
//! assert_eq!(mine, [1, 4, 7]);
//! assert!("0/3".parse::<Shard>().unwrap_err().contains("count from 1"));
//! ```

use serde::{Deserialize, Serialize};

/// Slice `index` of `count` (1 <= index <= count).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Shard {
    index: usize,
    count: usize,
}

impl Shard {
    /// Which slice, from 1.
    pub fn index(self) -> usize {
        self.index
    }

    /// How many slices the run is cut into.
    pub fn count(self) -> usize {
        self.count
    }

    /// Whether the episode at `episode_index` of the run's list is this slice's.
    pub fn takes(self, episode_index: usize) -> bool {
        episode_index % self.count == self.index - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = |why: String| {
            format!(
                "--shard `{s}`: {why}; write K/N, the K-th of N slices counted from 1, e.g. 1/4 to 4/4"
            )
        };
        let (k, n) = s
            .trim()
            .split_once('/')
            .ok_or_else(|| bad("no `/` between the slice and the count".into()))?;
        let index: usize = k
            .trim()
            .parse()
            .map_err(|_| bad(format!("the slice `{k}` is not a whole number")))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| bad(format!("the count `{n}` is not a whole number")))?;
        if count == 0 {
            return Err(bad("a run cannot be cut into 0 slices".into()));
        }
        if index == 0 {
            return Err(bad(
                "slices count from 1 (a Kubernetes JOB_COMPLETION_INDEX counts from 0: add 1)"
                    .into(),
            ));
        }
        if index > count {
            return Err(bad(format!("there is no slice {index} of {count}")));
        }
        Ok(Shard { index, count })
    }
}

impl Serialize for Shard {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Shard {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // a failed unwrap is a failed test
mod tests {
    use super::*;

    #[test]
    fn the_slices_of_a_run_take_every_episode_once_and_balanced() {
        let n = 4;
        let shards: Vec<Shard> = (1..=n)
            .map(|k| format!("{k}/{n}").parse().unwrap())
            .collect();
        let mut sizes = vec![0; n];
        for i in 0..103 {
            let owners: Vec<&Shard> = shards.iter().filter(|s| s.takes(i)).collect();
            assert_eq!(owners.len(), 1, "episode {i}");
            sizes[owners[0].index() - 1] += 1;
        }
        assert_eq!(sizes, [26, 26, 26, 25]);
        let whole: Shard = "1/1".parse().unwrap();
        assert!((0..10).all(|i| whole.takes(i)));
    }

    #[test]
    fn a_bad_shard_says_what_is_wrong_and_what_to_write() {
        let err = |s: &str| s.parse::<Shard>().unwrap_err();
        assert!(err("3").contains("no `/`"), "{}", err("3"));
        assert!(err("a/4").contains("slice `a`"), "{}", err("a/4"));
        assert!(err("1/-4").contains("count `-4`"), "{}", err("1/-4"));
        assert!(err("1/0").contains("0 slices"), "{}", err("1/0"));
        assert!(err("0/4").contains("count from 1"), "{}", err("0/4"));
        assert!(err("5/4").contains("no slice 5 of 4"), "{}", err("5/4"));
        assert!(err("5/4").contains("e.g. 1/4 to 4/4"), "{}", err("5/4"));
        assert_eq!(" 2 / 4 ".parse::<Shard>().unwrap().to_string(), "2/4");
    }

    #[test]
    fn a_shard_is_written_as_its_text() {
        let s: Shard = "3/7".parse().unwrap();
        assert_eq!(serde_json::to_string(&s).unwrap(), "\"3/7\"");
        assert_eq!(serde_json::from_str::<Shard>("\"3/7\"").unwrap(), s);
        assert!(serde_json::from_str::<Shard>("\"8/7\"").is_err());
    }
}
