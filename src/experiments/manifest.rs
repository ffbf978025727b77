//! The shard manifest (`manifest.json`) every experiment writes beside its `results.jsonl`, so `dsr merge`
//! can check that shards belong together before combining them.
//!
//! A manifest says which experiment ran, with which configuration (only the arguments that must match across
//! shards: not `--out`, `--shard` or `--json`), which slice of the trials this directory holds, and the package
//! version. The configuration's fingerprint is a 64-bit FNV-1a hash of its canonical JSON (keys sorted).

use std::io::Write;
use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};

use super::shard::Shard;

/// File name of the manifest inside an output directory.
pub const MANIFEST_FILE: &str = "manifest.json";
/// File name of the result records inside an output directory.
pub const RESULTS_FILE: &str = "results.jsonl";

/// One trial of an experiment: its index in the experiment's fixed trial order and a readable key.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrialEntry {
    /// 0-based trial index (what [`Shard::selects`] tests).
    pub index: usize,
    /// Human-readable key, e.g. `cluttered_2#40007`.
    pub key: String,
}

/// What one run (one shard, or a merge) wrote.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Experiment name, e.g. `exp1`; `dsr merge` looks up the report builder by it.
    pub experiment: String,
    /// Package version that produced the records.
    pub version: String,
    /// The arguments that must be equal across shards.
    pub config: serde_json::Value,
    /// [`fingerprint`] of `config`.
    pub fingerprint: String,
    /// The slice this directory holds (`0/1` for an unsharded run or a merge).
    pub shard: Shard,
    /// Number of trials in the whole experiment.
    pub trials_total: usize,
    /// The trials this directory holds, in trial order.
    pub trials: Vec<TrialEntry>,
    /// Lines in `results.jsonl`.
    pub records: usize,
    /// For a merge: the shard directories it combined, in shard order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub merged_from: Vec<String>,
    /// For a partial merge (`dsr merge --allow-missing`): the shard indices that were not given, so the
    /// report says it covers only part of the experiment.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing_shards: Vec<usize>,
    /// The shard count of the run a merge combined (0 for a shard or an unsharded run).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub merged_shard_count: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl Manifest {
    /// The manifest of shard `shard` of an experiment whose trials (all of them, in order) have `all_keys`.
    /// `records` is filled in by [`write_output`].
    pub fn new(
        experiment: &str,
        config: &impl Serialize,
        shard: Shard,
        all_keys: &[String],
    ) -> anyhow::Result<Self> {
        let config = serde_json::to_value(config).context("serialising the experiment configuration")?;
        let trials = shard
            .trials(all_keys.len())
            .map(|index| TrialEntry { index, key: all_keys[index].clone() })
            .collect();
        Ok(Self {
            experiment: experiment.to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            fingerprint: fingerprint(&config),
            config,
            shard,
            trials_total: all_keys.len(),
            trials,
            records: 0,
            merged_from: Vec::new(),
            missing_shards: Vec::new(),
            merged_shard_count: 0,
        })
    }

    /// One sentence on what part of the experiment this directory covers, for the reports: the shard, a full
    /// merge, or a partial merge naming the missing shards (`None` for a complete unsharded run).
    pub fn coverage_note(&self) -> Option<String> {
        let n = self.merged_shard_count;
        if !self.missing_shards.is_empty() {
            let missing: Vec<String> = self.missing_shards.iter().map(|i| i.to_string()).collect();
            Some(format!(
                "PARTIAL RESULTS: merged {} of {n} shards (missing shard(s) {}), so {} of the experiment's {} \
                 trials are in this report.",
                n - self.missing_shards.len(),
                missing.join(", "),
                self.trials.len(),
                self.trials_total
            ))
        } else if n > 1 {
            Some(format!(
                "Merged from all {n} shards: {} of {} trials.",
                self.trials.len(),
                self.trials_total
            ))
        } else if self.shard.count > 1 {
            Some(format!(
                "Shard {} only: {} of the experiment's {} trials (merge the shards with dsr merge).",
                self.shard,
                self.trials.len(),
                self.trials_total
            ))
        } else {
            None
        }
    }

    /// Reads `dir/manifest.json`.
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        let path = dir.join(MANIFEST_FILE);
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("{}: cannot read the shard manifest", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("{}: not a valid shard manifest", path.display()))
    }
}

/// A stable hex fingerprint of a JSON value: FNV-1a 64 over its canonical serialisation (object keys sorted,
/// which `serde_json::Value` guarantees without the `preserve_order` feature).
pub fn fingerprint(value: &serde_json::Value) -> String {
    let text = value.to_string();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Creates `dir` (and parents), with a one-line error when it cannot be created or written.
pub fn ensure_output_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the output directory {}", dir.display()))?;
    let probe = dir.join(".dsr-write-test");
    std::fs::write(&probe, b"")
        .with_context(|| format!("the output directory {} is not writable", dir.display()))?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// Writes `dir/results.jsonl` (one JSON line per record, in the order given) and `dir/manifest.json` (with
/// `records` set). Every record must carry a top-level `"trial"` field with its trial index: `dsr merge`
/// orders merged records by it.
pub fn write_output<T: Serialize>(dir: &Path, manifest: &mut Manifest, records: &[T]) -> anyhow::Result<()> {
    ensure_output_dir(dir)?;
    let lines = records
        .iter()
        .map(serde_json::to_string)
        .collect::<Result<Vec<_>, _>>()
        .context("serialising records")?;
    write_lines(dir, manifest, &lines)
}

/// As [`write_output`], for records already serialised to JSON lines.
pub fn write_lines(dir: &Path, manifest: &mut Manifest, lines: &[String]) -> anyhow::Result<()> {
    ensure_output_dir(dir)?;
    manifest.records = lines.len();
    let path = dir.join(RESULTS_FILE);
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(&path).with_context(|| format!("cannot create {}", path.display()))?,
    );
    for line in lines {
        f.write_all(line.as_bytes())?;
        f.write_all(b"\n")?;
    }
    f.flush().with_context(|| format!("writing {}", path.display()))?;
    let path = dir.join(MANIFEST_FILE);
    std::fs::write(&path, serde_json::to_string_pretty(manifest)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fingerprint_ignores_key_order_and_sees_values() {
        let a: serde_json::Value = serde_json::from_str(r#"{"frames": 200, "scenes": 20}"#).unwrap();
        let b: serde_json::Value = serde_json::from_str(r#"{"scenes": 20, "frames": 200}"#).unwrap();
        let c: serde_json::Value = serde_json::from_str(r#"{"scenes": 20, "frames": 201}"#).unwrap();
        assert_eq!(fingerprint(&a), fingerprint(&b));
        assert_ne!(fingerprint(&a), fingerprint(&c));
    }

    #[test]
    fn manifest_lists_the_shards_trials() {
        let keys: Vec<String> = (0..5).map(|k| format!("t{k}")).collect();
        let m =
            Manifest::new("exp1", &serde_json::json!({"x": 1}), Shard { index: 1, count: 2 }, &keys).unwrap();
        assert_eq!(m.trials.iter().map(|t| t.index).collect::<Vec<_>>(), vec![1, 3]);
        assert_eq!(m.trials[1].key, "t3");
        assert_eq!(m.trials_total, 5);
    }
}
