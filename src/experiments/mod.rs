//! The paper's experiments (`dsr exp1`, `dsr exp2`, `dsr exp3`) and what they share: sharding for scale-out,
//! the shard manifest, merging shard outputs, and the paper's published numbers.
//!
//! # How an experiment plugs into `dsr merge`
//!
//! 1. Give every trial a fixed index `0..n` (the same order on every machine) and a readable key; run only
//!    `shard.trials(n)` ([`shard::Shard`]).
//! 2. Every record (one JSON line) carries a top-level `"trial": <index>` field. Records of one trial keep
//!    the order they were written in.
//! 3. Write the outputs with [`manifest::Manifest::new`] (experiment name, the arguments that must match
//!    across shards — not `--out`, `--shard`, `--json` — the shard and all trial keys) and
//!    [`manifest::write_output`] (`results.jsonl` + `manifest.json`).
//! 4. Build the report from the JSON lines only, in a function with the [`Experiment::build_report`]
//!    signature, and call it at the end of the run too, so a shard, an unsharded run and a merge produce their
//!    reports the same way.
//! 5. Add one line to [`EXPERIMENTS`]: `Experiment { name: "exp2", build_report: exp2::build_report }`.
//!
//! `dsr merge OUT DIR...` then checks the shards ([`merge::check_shards`]), writes the merged
//! `results.jsonl` + `manifest.json` (shard `0/1`, `merged_from`) and calls the builder registered under the
//! manifest's experiment name.

pub mod exp1;
pub mod exp2;
pub mod exp3;
pub mod lines;
pub mod manifest;
pub mod merge;
pub mod paper;
pub mod placement;
pub mod plots;
pub mod pose_stats;
pub mod setup;
pub mod shard;

use std::path::Path;

use manifest::Manifest;

/// An experiment whose report `dsr merge` can rebuild.
pub struct Experiment {
    /// The name written in its manifests (`exp1`, ...).
    pub name: &'static str,
    /// Rebuilds `report.html` and its plots in `out` from the experiment's `results.jsonl` lines (already
    /// written there, in trial order) and returns the summary table printed to stdout.
    pub build_report: fn(out: &Path, manifest: &Manifest, lines: &[String]) -> anyhow::Result<String>,
}

/// Every experiment `dsr merge` knows, by name.
pub static EXPERIMENTS: &[Experiment] = &[
    Experiment { name: exp1::EXPERIMENT, build_report: exp1::build_report },
    Experiment { name: exp2::EXPERIMENT, build_report: exp2::build_report },
    Experiment { name: exp3::EXPERIMENT, build_report: exp3::build_report },
];

/// The registered experiment called `name`.
pub fn find(name: &str) -> Option<&'static Experiment> {
    EXPERIMENTS.iter().find(|e| e.name == name)
}
