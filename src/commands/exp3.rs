//! `dsr exp3`: the paper's funnel-insertion experiment (see `experiments::exp3`).

use std::path::PathBuf;

use clap::Args;

use crate::experiments::exp3::{run as run_exp3, Exp3Config};
use crate::experiments::setup::PerceptionOptions;
use crate::experiments::shard::Shard;

/// Arguments of `dsr exp3`.
#[derive(Debug, Args)]
pub struct Exp3Args {
    /// Builtin scene name or scene TOML path (its engine is moved to each placement).
    #[arg(long, default_value = "oil_change")]
    pub scene: String,
    /// Random engine placements within reach [default: 10; with --quick 1].
    #[arg(long)]
    pub poses: Option<usize>,
    /// Insertions per placement and pose source, each from its own look [default: 5; with --quick 2].
    #[arg(long)]
    pub insertions: Option<usize>,
    /// Frames in each look [default: 10; with --quick 4].
    #[arg(long)]
    pub frames: Option<usize>,
    /// Seed of the placements (scene, look and noise seeds are drawn from it).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// CI-sized run: 1 placement, 2 insertions, 4-frame looks (unless given).
    #[arg(long)]
    pub quick: bool,
    /// Skip the physical insertions (estimates only).
    #[arg(long)]
    pub no_trials: bool,
    /// Run only shard I of N (`I/N`, 0-based); combine the shard directories with `dsr merge`.
    #[arg(long, default_value = "0/1")]
    pub shard: Shard,
    /// Output directory (results.jsonl, manifest.json, report.html, SVG plots).
    #[arg(long, default_value = "out/exp3")]
    pub out: PathBuf,
    /// Print one JSON object (the summary) instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Perception options.
    #[command(flatten)]
    pub perception: PerceptionOptions,
}

/// Runs `dsr exp3`.
pub fn run(args: &Exp3Args) -> anyhow::Result<()> {
    let pick =
        |v: Option<usize>, full: usize, quick: usize| v.unwrap_or(if args.quick { quick } else { full });
    let config = Exp3Config {
        scene: args.scene.clone(),
        poses: pick(args.poses, 10, 1),
        insertions: pick(args.insertions, 5, 2),
        frames: pick(args.frames, 10, 4),
        seed: args.seed,
        trials: !args.no_trials,
        perception: args.perception.config()?,
    };
    let outcome = run_exp3(&config, &args.perception, args.shard, &args.out, !args.json)?;
    if args.json {
        let mut v = serde_json::to_value(&outcome.summary)?;
        v["report"] = serde_json::json!(outcome.report);
        v["wall_s"] = serde_json::json!(outcome.wall_s);
        println!("{v}");
    } else {
        print!("{}", outcome.table);
        println!("report: {}  ({:.1} s)", outcome.report.display(), outcome.wall_s);
    }
    Ok(())
}
