//! `dsr merge OUT DIR...`: combines an experiment's shard directories (each with `manifest.json` and
//! `results.jsonl`) into `OUT` and rebuilds the report there. See `experiments::merge` for the checks.

use std::path::PathBuf;

use clap::Args;

use crate::experiments::merge::merge;

/// Arguments of `dsr merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Output directory for the merged results.jsonl, manifest.json and report.
    pub out: PathBuf,
    /// The shard directories (every shard of one run, each once, any order).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Merge the shards given even if some of the run's shards are missing (e.g. failed array tasks); the
    /// manifest and the report then say which shards are missing. Duplicates and mismatches stay errors.
    #[arg(long)]
    pub allow_missing: bool,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `dsr merge`.
pub fn run(args: &MergeArgs) -> anyhow::Result<()> {
    let s = merge(&args.out, &args.dirs, args.allow_missing)?;
    if args.json {
        println!("{}", serde_json::to_string(&s)?);
    } else {
        println!(
            "merged {} shard(s) of {}: {} trials, {} records -> {}",
            s.shards,
            s.experiment,
            s.trials,
            s.records,
            s.out.display()
        );
        if !s.missing_shards.is_empty() {
            let m: Vec<String> = s.missing_shards.iter().map(|i| i.to_string()).collect();
            println!("PARTIAL: missing shard(s) {} (--allow-missing)", m.join(", "));
        }
        print!("{}", s.summary);
    }
    Ok(())
}
