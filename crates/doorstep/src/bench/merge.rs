//! `bench merge`: the shards of one campaign (`bench --shard K/N`) joined
//! into the run they are slices of.
//!
//! The shards must be all `N` slices of one run, each once: the same suite,
//! targets, methods, configuration (its hash) and binary (its revision), and
//! every flight of the run in exactly one of them. [`merge`] checks that and
//! puts the lines back in the run's order; [`super::write_run`] then writes
//! the same files as the whole run would have.

use super::shard::Shard;
use super::summary::Summary;
use super::{ReadLine, RunMeta, SUMMARY_FILE, read_results};
use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The run that shards make up, and its flights in the run's order.
#[derive(Debug)]
pub struct Merged {
    /// The run, as a whole run's `summary.json` describes it (no shard).
    pub run: RunMeta,
    /// Its flights, in suite order and then method order.
    pub lines: Vec<ReadLine>,
    /// The shards' wall-clock seconds, added.
    pub wall_s: f64,
}

/// One shard's folder, read.
struct ShardDir {
    dir: PathBuf,
    summary: Summary,
    shard: Shard,
    lines: Vec<ReadLine>,
}

fn read_shard(dir: &Path) -> Result<ShardDir> {
    let path = dir.join(SUMMARY_FILE);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "could not read {}: is {} the --out of a finished `doorstep bench --shard K/N`? \
             (a shard still flying has only partial.jsonl)",
            path.display(),
            dir.display()
        )
    })?;
    let summary: Summary = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not the summary of `doorstep bench` (from another version?)",
            path.display()
        )
    })?;
    let Some(shard) = summary.run.shard else {
        bail!(
            "{} holds a whole run (it was flown without --shard): there is nothing to merge it with",
            dir.display()
        );
    };
    let lines = read_results(dir)?;
    if lines.len() != summary.episodes {
        bail!(
            "{} has {} result lines but its summary counts {}: the folder is damaged or half \
             copied; fly shard {shard} again",
            dir.display(),
            lines.len(),
            summary.episodes
        );
    }
    Ok(ShardDir {
        dir: dir.to_path_buf(),
        summary,
        shard,
        lines,
    })
}

/// The fields in which `b` differs from `a`, with both values, e.g.
/// `suite ("paper-20" against "empirical")`.
fn differences(a: &RunMeta, b: &RunMeta) -> Result<Vec<String>> {
    let as_map = |m: &RunMeta| -> Result<serde_json::Map<String, serde_json::Value>> {
        let mut m = m.clone();
        m.shard = None;
        match serde_json::to_value(&m).context("internal: a run as JSON")? {
            serde_json::Value::Object(o) => Ok(o),
            _ => bail!("internal: a run is not a JSON object"),
        }
    };
    let (a, b) = (as_map(a)?, as_map(b)?);
    Ok(a.iter()
        .filter(|(k, v)| b.get(*k) != Some(*v))
        .map(|(k, v)| {
            let other = b.get(k).map(|x| x.to_string()).unwrap_or("nothing".into());
            format!("{k} ({other} against {v})")
        })
        .collect())
}

/// Reads the shard folders `dirs` and joins them, refusing shards of
/// different runs, shards given twice or missing, and lines that are not
/// where they belong.
pub fn merge(dirs: &[PathBuf]) -> Result<Merged> {
    let Some(first_dir) = dirs.first() else {
        bail!("bench merge needs the shards' folders: doorstep bench merge DIR... --out DIR");
    };
    let shards: Vec<ShardDir> = dirs.iter().map(|d| read_shard(d)).collect::<Result<_>>()?;
    let first = shards.first().context("internal: no shard read")?;
    let count = first.shard.count();
    for s in &shards[1..] {
        if s.shard.count() != count {
            bail!(
                "{} is shard {} but {} is shard {}: shards of one campaign are cut into the same \
                 number of slices",
                s.dir.display(),
                s.shard,
                first.dir.display(),
                first.shard
            );
        }
        let diff = differences(&first.summary.run, &s.summary.run)?;
        if !diff.is_empty() {
            bail!(
                "{} is not a shard of the same run as {}: it differs in {}. Shards of one \
                 campaign share its command line (but --shard and --out) and its binary; fly \
                 the odd one again",
                s.dir.display(),
                first_dir.display(),
                diff.join(", ")
            );
        }
    }
    let mut by_index: BTreeMap<usize, &Path> = BTreeMap::new();
    for s in &shards {
        if let Some(other) = by_index.insert(s.shard.index(), &s.dir) {
            bail!(
                "shard {} is given twice ({} and {}): give each of the {count} shards once",
                s.shard,
                other.display(),
                s.dir.display()
            );
        }
    }
    let missing: Vec<String> = (1..=count)
        .filter(|k| !by_index.contains_key(k))
        .map(|k| format!("{k}/{count}"))
        .collect();
    if !missing.is_empty() {
        bail!(
            "missing shards: {} (given: {}); a merge needs all {count}: fly the missing ones \
             with --shard and merge again",
            missing.join(", "),
            by_index
                .keys()
                .map(|k| format!("{k}/{count}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let run = RunMeta {
        shard: None,
        ..first.summary.run.clone()
    };
    // Each flight once, in the shard that owns its episode, of this run.
    let method_rank = |name: &str| run.methods.iter().position(|m| m.cli_name() == name);
    let mut flights: BTreeMap<(usize, usize), (ReadLine, PathBuf)> = BTreeMap::new();
    let mut wall_s = 0.0;
    for s in shards {
        wall_s += s.summary.wall_s;
        for l in s.lines {
            let i = l.line.episode_index;
            let what = format!(
                "{}'s flight of episode {i} ({} {}, method {})",
                s.dir.display(),
                l.line.result.scene,
                l.line.result.target,
                l.line.result.method
            );
            if l.line.config_hash != run.config_hash || l.line.revision != run.revision {
                bail!(
                    "{what} was flown with config {} at revision {}, its summary says {} at {}: \
                     the folder mixes two runs; fly shard {} again",
                    l.line.config_hash,
                    l.line.revision,
                    run.config_hash,
                    run.revision,
                    s.shard
                );
            }
            if !s.shard.takes(i) {
                bail!(
                    "{what} belongs to another shard than {}: the folder mixes shards",
                    s.shard
                );
            }
            let Some(rank) = method_rank(&l.line.result.method) else {
                bail!("{what} is of a method the run did not ask for");
            };
            if let Some((_, other)) = flights.insert((i, rank), (l, s.dir.clone())) {
                bail!(
                    "{what} is also in {}: a flight is merged once",
                    other.display()
                );
            }
        }
    }
    if flights.len() != run.run_flights {
        bail!(
            "the shards hold {} flights but the run has {}: a shard folder is incomplete",
            flights.len(),
            run.run_flights
        );
    }
    Ok(Merged {
        run,
        lines: flights.into_values().map(|(l, _)| l).collect(),
        wall_s,
    })
}
