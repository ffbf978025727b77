//! `dsr merge OUT DIR...`: combines the shard directories of one experiment into one, checks that they belong
//! together, and rebuilds the report with the experiment's registered builder ([`super::EXPERIMENTS`]).
//!
//! Checks, each a one-line error: a shard given twice, a missing shard, shards of different experiments,
//! versions, configurations (naming the arguments that differ) or shard counts, records of trials a shard does
//! not hold, and malformed lines (file and line number).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Serialize;
use thiserror::Error;

use super::manifest::{write_lines, Manifest, RESULTS_FILE};
use super::shard::Shard;

/// Why shards cannot be merged.
#[derive(Debug, Error)]
pub enum MergeError {
    /// No directories given.
    #[error("nothing to merge: give at least one shard directory")]
    NoShards,
    /// The output directory is one of the inputs.
    #[error("the merge output {0} is one of the shard directories; pick a new directory")]
    OutputIsInput(PathBuf),
    /// Shards of different experiments.
    #[error("{dir} holds experiment `{found}`, but {first} holds `{expected}`")]
    Experiment {
        /// The odd directory.
        dir: PathBuf,
        /// Its experiment.
        found: String,
        /// The first directory.
        first: PathBuf,
        /// The first directory's experiment.
        expected: String,
    },
    /// Shards written by different versions.
    #[error("{dir} was written by version {found}, but {first} by {expected}")]
    Version {
        /// The odd directory.
        dir: PathBuf,
        /// Its version.
        found: String,
        /// The first directory.
        first: PathBuf,
        /// The first directory's version.
        expected: String,
    },
    /// Shards run with different arguments.
    #[error("{dir} was run with a different configuration than {first}: {differences}")]
    Config {
        /// The odd directory.
        dir: PathBuf,
        /// The first directory.
        first: PathBuf,
        /// `key: a vs b`, comma separated.
        differences: String,
    },
    /// Shards of different shard counts.
    #[error("{dir} is shard {found} but {first} is shard {expected}: the shard counts differ")]
    Count {
        /// The odd directory.
        dir: PathBuf,
        /// Its shard.
        found: Shard,
        /// The first directory.
        first: PathBuf,
        /// The first directory's shard.
        expected: Shard,
    },
    /// The same shard twice.
    #[error("shard {shard} given twice: {a} and {b}")]
    Duplicate {
        /// The shard.
        shard: Shard,
        /// First directory holding it.
        a: PathBuf,
        /// Second directory holding it.
        b: PathBuf,
    },
    /// Shards missing.
    #[error("missing shard(s) {missing} of {count}: got only {present}")]
    Missing {
        /// Missing indices, comma separated.
        missing: String,
        /// Shard count.
        count: usize,
        /// Present indices, comma separated.
        present: String,
    },
    /// A line that is not a JSON record with a `trial` index.
    #[error("{file}:{line}: {message}")]
    BadRecord {
        /// The results file.
        file: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The manifest's trial list disagrees with the shard.
    #[error("{dir}: the manifest lists trials that shard {shard} does not select (or misses some)")]
    TrialList {
        /// The directory.
        dir: PathBuf,
        /// Its shard.
        shard: Shard,
    },
    /// No report builder registered for the experiment.
    #[error("no report builder for experiment `{0}` (known: {1})")]
    UnknownExperiment(String, String),
}

/// One shard directory, read.
#[derive(Debug)]
pub struct ShardDir {
    /// The directory.
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
    /// Its records, as (trial index, JSON line), in file order.
    pub records: Vec<(usize, String)>,
}

/// Reads `dir/manifest.json` and `dir/results.jsonl`, checking each record's `trial` index against the manifest.
pub fn read_shard(dir: &Path) -> anyhow::Result<ShardDir> {
    let manifest = Manifest::read(dir)?;
    let expected: Vec<usize> = manifest.shard.trials(manifest.trials_total).collect();
    let listed: Vec<usize> = manifest.trials.iter().map(|t| t.index).collect();
    if expected != listed {
        return Err(MergeError::TrialList { dir: dir.to_path_buf(), shard: manifest.shard }.into());
    }
    let file = dir.join(RESULTS_FILE);
    let text = std::fs::read_to_string(&file)
        .with_context(|| format!("{}: cannot read the results", file.display()))?;
    let mut records = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let bad = |message: String| MergeError::BadRecord { file: file.clone(), line: i + 1, message };
        let value: serde_json::Value =
            serde_json::from_str(line).map_err(|e| bad(format!("not a JSON record ({e})")))?;
        let trial = value
            .get("trial")
            .and_then(|t| t.as_u64())
            .ok_or_else(|| bad("record has no integer `trial` field".into()))? as usize;
        if !manifest.shard.selects(trial) || trial >= manifest.trials_total {
            return Err(bad(format!(
                "record of trial {trial}, which shard {} of {} trials does not hold",
                manifest.shard, manifest.trials_total
            ))
            .into());
        }
        records.push((trial, line.to_string()));
    }
    Ok(ShardDir { dir: dir.to_path_buf(), manifest, records })
}

/// The top-level configuration keys whose values differ, as `key: a vs b`.
fn config_differences(a: &serde_json::Value, b: &serde_json::Value) -> String {
    let empty = serde_json::Map::new();
    let (ma, mb) = (a.as_object().unwrap_or(&empty), b.as_object().unwrap_or(&empty));
    let mut keys: Vec<&String> = ma.keys().chain(mb.keys()).collect();
    keys.sort();
    keys.dedup();
    let null = serde_json::Value::Null;
    let diffs: Vec<String> = keys
        .into_iter()
        .filter_map(|k| {
            let (va, vb) = (ma.get(k).unwrap_or(&null), mb.get(k).unwrap_or(&null));
            (va != vb).then(|| format!("{k}: {vb} vs {va}"))
        })
        .collect();
    if diffs.is_empty() {
        "(fingerprints differ)".into()
    } else {
        diffs.join(", ")
    }
}

/// Checks that `shards` are exactly the `N` shards of one run of one experiment; returns them in shard order.
/// With `allow_missing`, shards may be missing (a partial merge; [`combine`] records which); duplicates and
/// mismatches are still errors.
pub fn check_shards(mut shards: Vec<ShardDir>, allow_missing: bool) -> Result<Vec<ShardDir>, MergeError> {
    let Some(first) = shards.first() else { return Err(MergeError::NoShards) };
    let (fm, fdir) = (&first.manifest, first.dir.clone());
    for s in &shards[1..] {
        let m = &s.manifest;
        if m.experiment != fm.experiment {
            return Err(MergeError::Experiment {
                dir: s.dir.clone(),
                found: m.experiment.clone(),
                first: fdir,
                expected: fm.experiment.clone(),
            });
        }
        if m.version != fm.version {
            return Err(MergeError::Version {
                dir: s.dir.clone(),
                found: m.version.clone(),
                first: fdir,
                expected: fm.version.clone(),
            });
        }
        if m.fingerprint != fm.fingerprint || m.config != fm.config || m.trials_total != fm.trials_total {
            return Err(MergeError::Config {
                dir: s.dir.clone(),
                first: fdir,
                differences: config_differences(&fm.config, &m.config),
            });
        }
        if m.shard.count != fm.shard.count {
            return Err(MergeError::Count {
                dir: s.dir.clone(),
                found: m.shard,
                first: fdir,
                expected: fm.shard,
            });
        }
    }
    let count = fm.shard.count;
    let mut by_index: BTreeMap<usize, PathBuf> = BTreeMap::new();
    for s in &shards {
        if let Some(a) = by_index.insert(s.manifest.shard.index, s.dir.clone()) {
            return Err(MergeError::Duplicate { shard: s.manifest.shard, a, b: s.dir.clone() });
        }
    }
    let missing: Vec<String> =
        (0..count).filter(|i| !by_index.contains_key(i)).map(|i| i.to_string()).collect();
    if !missing.is_empty() && !allow_missing {
        return Err(MergeError::Missing {
            missing: missing.join(", "),
            count,
            present: by_index.keys().map(|i| i.to_string()).collect::<Vec<_>>().join(", "),
        });
    }
    shards.sort_by_key(|s| s.manifest.shard.index);
    Ok(shards)
}

/// Merges checked shards: records ordered by trial index (file order within a trial), and a manifest for the
/// whole experiment (shard `0/1`) listing the inputs and, for a partial merge, the missing shards.
pub fn combine(shards: &[ShardDir]) -> (Manifest, Vec<String>) {
    let mut records: Vec<&(usize, String)> = shards.iter().flat_map(|s| &s.records).collect();
    // Stable: within a trial the shard's own order is kept.
    records.sort_by_key(|(trial, _)| *trial);
    let first = &shards[0].manifest;
    let mut trials: Vec<_> = shards.iter().flat_map(|s| s.manifest.trials.iter().cloned()).collect();
    trials.sort_by_key(|t| t.index);
    let count = first.shard.count;
    let present: Vec<usize> = shards.iter().map(|s| s.manifest.shard.index).collect();
    let manifest = Manifest {
        shard: Shard::ALL,
        trials,
        records: records.len(),
        merged_from: shards.iter().map(|s| s.dir.display().to_string()).collect(),
        missing_shards: (0..count).filter(|i| !present.contains(i)).collect(),
        merged_shard_count: count,
        ..first.clone()
    };
    (manifest, records.into_iter().map(|(_, l)| l.clone()).collect())
}

/// What `dsr merge` reports.
#[derive(Debug, Serialize)]
pub struct MergeSummary {
    /// Experiment name.
    pub experiment: String,
    /// Shards combined.
    pub shards: usize,
    /// Trials in the merged output.
    pub trials: usize,
    /// Records in the merged output.
    pub records: usize,
    /// Shards not given (a partial merge with `--allow-missing`).
    pub missing_shards: Vec<usize>,
    /// Output directory.
    pub out: PathBuf,
    /// The summary text the experiment's report builder returned.
    pub summary: String,
}

/// Reads, checks and merges `dirs` into `out`, then rebuilds the report there. With `allow_missing` a
/// partial set of shards is merged and the manifest and report say which shards are missing.
pub fn merge(out: &Path, dirs: &[PathBuf], allow_missing: bool) -> anyhow::Result<MergeSummary> {
    if dirs.is_empty() {
        return Err(MergeError::NoShards.into());
    }
    let canon = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let out_c = canon(out);
    if let Some(d) = dirs.iter().find(|d| canon(d) == out_c) {
        return Err(MergeError::OutputIsInput(d.clone()).into());
    }
    let shards = dirs.iter().map(|d| read_shard(d)).collect::<anyhow::Result<Vec<_>>>()?;
    let shards = check_shards(shards, allow_missing)?;
    let (mut manifest, lines) = combine(&shards);
    let experiment = super::find(&manifest.experiment).ok_or_else(|| {
        MergeError::UnknownExperiment(
            manifest.experiment.clone(),
            super::EXPERIMENTS.iter().map(|e| e.name).collect::<Vec<_>>().join(", "),
        )
    })?;
    write_lines(out, &mut manifest, &lines)?;
    let summary = (experiment.build_report)(out, &manifest, &lines)
        .with_context(|| format!("rebuilding the {} report in {}", manifest.experiment, out.display()))?;
    Ok(MergeSummary {
        experiment: manifest.experiment.clone(),
        shards: shards.len(),
        trials: manifest.trials.len(),
        records: lines.len(),
        missing_shards: manifest.missing_shards.clone(),
        out: out.to_path_buf(),
        summary,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shard_dir(dir: &str, index: usize, count: usize, frames: u64) -> ShardDir {
        let keys: Vec<String> = (0..4).map(|k| format!("t{k}")).collect();
        let shard = Shard { index, count };
        let manifest = Manifest::new("exp1", &serde_json::json!({"frames": frames}), shard, &keys).unwrap();
        let records = shard.trials(4).map(|k| (k, format!("{{\"trial\":{k}}}"))).collect();
        ShardDir { dir: PathBuf::from(dir), manifest, records }
    }

    #[test]
    fn merges_in_trial_order() {
        let shards = check_shards(vec![shard_dir("b", 1, 2, 10), shard_dir("a", 0, 2, 10)], false).unwrap();
        let (m, lines) = combine(&shards);
        assert_eq!(m.shard, Shard::ALL);
        assert_eq!(m.trials.len(), 4);
        assert_eq!(lines, vec!["{\"trial\":0}", "{\"trial\":1}", "{\"trial\":2}", "{\"trial\":3}"]);
        assert_eq!(m.merged_from, vec!["a", "b"]);
        assert!(m.missing_shards.is_empty());
        assert_eq!(m.coverage_note().unwrap(), "Merged from all 2 shards: 4 of 4 trials.");
    }

    #[test]
    fn partial_merge_only_when_allowed_and_says_so() {
        let shards = || vec![shard_dir("a", 0, 3, 10), shard_dir("c", 2, 3, 10)];
        assert!(matches!(check_shards(shards(), false), Err(MergeError::Missing { .. })));
        let ok = check_shards(shards(), true).unwrap();
        let (m, lines) = combine(&ok);
        assert_eq!(m.missing_shards, vec![1]);
        assert_eq!(lines, vec!["{\"trial\":0}", "{\"trial\":2}", "{\"trial\":3}"]);
        let note = m.coverage_note().unwrap();
        assert!(note.starts_with("PARTIAL RESULTS: merged 2 of 3 shards (missing shard(s) 1)"), "{note}");
        assert!(note.contains("3 of the experiment's 4 trials"), "{note}");
        // Duplicates stay errors in a partial merge.
        let dup = check_shards(vec![shard_dir("a", 0, 3, 10), shard_dir("b", 0, 3, 10)], true);
        assert!(matches!(dup, Err(MergeError::Duplicate { .. })));
    }

    #[test]
    fn detects_duplicate_missing_and_mismatched_shards() {
        let dup = check_shards(vec![shard_dir("a", 0, 3, 10), shard_dir("b", 0, 3, 10)], false).unwrap_err();
        assert!(matches!(dup, MergeError::Duplicate { .. }), "{dup}");
        assert!(dup.to_string().contains("given twice"), "{dup}");
        let missing =
            check_shards(vec![shard_dir("a", 0, 3, 10), shard_dir("c", 2, 3, 10)], false).unwrap_err();
        assert_eq!(missing.to_string(), "missing shard(s) 1 of 3: got only 0, 2");
        let config =
            check_shards(vec![shard_dir("a", 0, 2, 10), shard_dir("b", 1, 2, 20)], false).unwrap_err();
        assert!(config.to_string().contains("frames: 20 vs 10"), "{config}");
        let count =
            check_shards(vec![shard_dir("a", 0, 2, 10), shard_dir("b", 1, 3, 10)], false).unwrap_err();
        assert!(matches!(count, MergeError::Count { .. }), "{count}");
    }
}
