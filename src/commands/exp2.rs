//! `dsr exp2`: the paper's cap-grasp experiment (see `experiments::exp2`).

use std::path::PathBuf;

use clap::Args;

use crate::experiments::exp2::{run as run_exp2, Exp2Config};
use crate::experiments::setup::PerceptionOptions;
use crate::experiments::shard::Shard;

/// Arguments of `dsr exp2`.
#[derive(Debug, Args)]
pub struct Exp2Args {
    /// Builtin scene name or scene TOML path (its engine is moved to each placement).
    #[arg(long, default_value = "oil_change")]
    pub scene: String,
    /// Random engine placements within reach [default: 20; with --quick 2].
    #[arg(long)]
    pub poses: Option<usize>,
    /// Frames in each look (head poses of the scene's sweep) [default: 30; with --quick 6].
    #[arg(long)]
    pub frames: Option<usize>,
    /// Frames at the start of each look left out of the range/σ statistics, while the map is being built
    /// [default: 5; with --quick 2].
    #[arg(long)]
    pub warmup: Option<usize>,
    /// Seed of the placements (each placement's scene and noise seeds are drawn from it).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// CI-sized run: 2 placements, 6 frames, warm-up 2 (unless given).
    #[arg(long)]
    pub quick: bool,
    /// Skip the physical grasps (estimates only).
    #[arg(long)]
    pub no_trials: bool,
    /// Run only shard I of N (`I/N`, 0-based); combine the shard directories with `dsr merge`.
    #[arg(long, default_value = "0/1")]
    pub shard: Shard,
    /// Output directory (results.jsonl, manifest.json, report.html, SVG plots).
    #[arg(long, default_value = "out/exp2")]
    pub out: PathBuf,
    /// Print one JSON object (the summary) instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Perception options.
    #[command(flatten)]
    pub perception: PerceptionOptions,
}

/// Runs `dsr exp2`.
pub fn run(args: &Exp2Args) -> anyhow::Result<()> {
    let pick =
        |v: Option<usize>, full: usize, quick: usize| v.unwrap_or(if args.quick { quick } else { full });
    let config = Exp2Config {
        scene: args.scene.clone(),
        poses: pick(args.poses, 20, 2),
        frames: pick(args.frames, 30, 6),
        warmup: pick(args.warmup, 5, 2),
        seed: args.seed,
        trials: !args.no_trials,
        perception: args.perception.config()?,
    };
    let outcome = run_exp2(&config, &args.perception, args.shard, &args.out, !args.json)?;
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
