//! Which of a run's flights `bench --log` writes an MCAP log for
//! ([`crate::mcap_log`]): `HOUSE`, `HOUSE:TARGET` or `HOUSE:TARGET:START`,
//! the house as `--only` names it (a generator seed, or with `--suite osm`
//! a house index), the target as `--targets` does, the start by its index
//! within the house (0 is the centre). Every method flying a picked
//! episode writes its own log.
//!
//! ```
//! use doorstep::bench::log_pick::LogPick;
//! use doorstep_core::DeliveryTarget;
//! let p: LogPick = "101:front-door".parse().unwrap();
//! assert!(p.takes(101, DeliveryTarget::FrontDoor, 3));
//! assert!(!p.takes(101, DeliveryTarget::BackYard, 0));
//! assert!("101:nowhere".parse::<LogPick>().unwrap_err().contains("HOUSE:TARGET:START"));
//! ```

use doorstep_core::DeliveryTarget;

/// One `--log` selector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogPick {
    /// The house.
    pub house: u64,
    /// Only this target; `None`: every target.
    pub target: Option<DeliveryTarget>,
    /// Only this start; `None`: every start.
    pub start: Option<u32>,
}

impl LogPick {
    /// Whether the flight of `house`, `target` and start `start` is picked.
    pub fn takes(&self, house: u64, target: DeliveryTarget, start: u32) -> bool {
        self.house == house
            && self.target.is_none_or(|t| t == target)
            && self.start.is_none_or(|s| s == start)
    }
}

impl std::str::FromStr for LogPick {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = |why: String| {
            format!(
                "--log `{s}`: {why}; write HOUSE, HOUSE:TARGET or HOUSE:TARGET:START, \
                 e.g. 101 or 101:front-door:0"
            )
        };
        let mut parts = s.trim().split(':');
        let house = parts
            .next()
            .unwrap_or_default()
            .trim()
            .parse::<u64>()
            .map_err(|e| bad(format!("the house is not a number ({e})")))?;
        let target = parts
            .next()
            .map(|t| t.trim().parse::<DeliveryTarget>())
            .transpose()
            .map_err(|e| bad(e.to_string()))?;
        let start = parts
            .next()
            .map(|k| k.trim().parse::<u32>())
            .transpose()
            .map_err(|e| bad(format!("the start is not a number ({e})")))?;
        if parts.next().is_some() {
            return Err(bad("too many parts".into()));
        }
        Ok(Self {
            house,
            target,
            start,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_part_narrows_the_pick() {
        let house: LogPick = "7".parse().unwrap();
        assert!(house.takes(7, DeliveryTarget::BackYard, 2));
        assert!(!house.takes(8, DeliveryTarget::BackYard, 2));
        let start: LogPick = "7:back-yard:2".parse().unwrap();
        assert!(start.takes(7, DeliveryTarget::BackYard, 2));
        assert!(!start.takes(7, DeliveryTarget::BackYard, 1));
    }

    #[test]
    fn a_bad_selector_says_how_to_write_one() {
        for bad in ["", "x", "7:back-yard:x", "7:back-yard:1:2"] {
            let e = bad.parse::<LogPick>().expect_err(bad);
            assert!(e.contains("HOUSE:TARGET:START"), "{e}");
        }
    }
}
