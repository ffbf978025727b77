//! `dsr exp1`: experiment 1 (the LabelFusion benchmark analog), SegICP vs SegICP-DSR per frame over seeded
//! cluttered scene sweeps, with the paper's numbers beside ours. See `experiments::exp1`.

use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use crate::experiments::exp1::{self, Exp1Config, Exp1Row};
use crate::experiments::setup::PerceptionOptions;
use crate::experiments::shard::Shard;
use crate::pipeline::calibration::CalibrationUsed;

/// Arguments of `dsr exp1`.
#[derive(Debug, Args)]
pub struct Exp1Args {
    /// Run seed (scene placements, sensor noise).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Scene sweeps (trials); default 20, or 2 with --quick.
    #[arg(long)]
    pub scenes: Option<usize>,
    /// Frames per sweep; default 200, or 10 with --quick.
    #[arg(long)]
    pub frames: Option<usize>,
    /// A few frames of a few scenes (2 × 10), for CI.
    #[arg(long)]
    pub quick: bool,
    /// Scenes cycled over the trials (builtin names or scene TOML paths), comma separated.
    #[arg(long, value_delimiter = ',', default_value = "cluttered_1,cluttered_2,cluttered_3")]
    pub scene_set: Vec<String>,
    /// Visible pixels of an object (true label image) for the frame to count for it.
    #[arg(long, default_value_t = 500)]
    pub min_visible_px: usize,
    /// Run only this slice of the scenes: shard I of N (0-based), then `dsr merge`.
    #[arg(long, default_value = "0/1")]
    pub shard: Shard,
    /// Output directory (results.jsonl, manifest.json, report.html, plots/).
    #[arg(long, default_value = "out/exp1")]
    pub out: PathBuf,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub perception: PerceptionOptions,
}

impl Exp1Args {
    /// The configuration recorded in the manifest (what must match across shards).
    ///
    /// # Errors
    /// A bad `--fusion-params` file.
    pub fn config(&self) -> anyhow::Result<Exp1Config> {
        Ok(Exp1Config {
            seed: self.seed,
            scenes: self.scenes.unwrap_or(if self.quick { 2 } else { 20 }),
            frames: self.frames.unwrap_or(if self.quick { 10 } else { 200 }),
            scene_set: self.scene_set.clone(),
            min_visible_px: self.min_visible_px,
            perception: self.perception.config()?,
        })
    }
}

/// What `dsr exp1 --json` prints.
#[derive(Debug, Serialize)]
pub struct Exp1Summary {
    /// The configuration.
    pub config: Exp1Config,
    /// This run's shard.
    pub shard: Shard,
    /// Trials run.
    pub trials: usize,
    /// Records written.
    pub records: usize,
    /// Summary rows (scored frames only).
    pub rows: Vec<Exp1Row>,
    /// Where the camera parameters came from.
    pub calibration_used: CalibrationUsed,
    /// Output directory.
    pub out: PathBuf,
    /// Wall time, s.
    pub wall_s: f64,
}

/// Runs `dsr exp1`.
pub fn run(args: &Exp1Args) -> anyhow::Result<()> {
    let cfg = args.config()?;
    let r = exp1::run(&cfg, &args.perception, args.shard, &args.out, !args.json)?;
    let lines = r.records.iter().map(serde_json::to_string).collect::<Result<Vec<_>, _>>()?;
    let table = (exp1::build_report)(&args.out, &r.manifest, &lines)?;
    if args.json {
        let summary = Exp1Summary {
            rows: exp1::summarize(&r.records),
            config: cfg,
            shard: args.shard,
            trials: r.manifest.trials.len(),
            records: r.records.len(),
            calibration_used: r.calibration_used,
            out: args.out.clone(),
            wall_s: r.wall_s,
        };
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!(
            "exp1 shard {}: {} of {} scenes × {} frames; labels {:?}, calibration {:?}",
            args.shard,
            r.manifest.trials.len(),
            cfg.scenes,
            cfg.frames,
            cfg.perception.labels,
            cfg.perception.calibration
        );
        print!("{table}");
        println!("report: {}  ({:.1} s)", args.out.join("report.html").display(), r.wall_s);
    }
    Ok(())
}
