//! `dsr`: the SegICP-DSR command line.
//!
//! Each subcommand lives in its own module under `commands/`; adding one is one variant in [`Command`] plus
//! one match arm in `main`.

mod commands;
#[allow(dead_code)] // used by the experiment commands as they land
mod experiments;
mod pipeline;
mod report;

use clap::{Parser, Subcommand};
use tracing_subscriber::EnvFilter;

/// SegICP-DSR in simulation: Kinect1 simulator, dense semantic reconstruction, registration, manipulation.
#[derive(Debug, Parser)]
#[command(name = "dsr", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The main job: sweep the head over the scene, estimate object poses with SegICP and SegICP-DSR, report.
    Demo(commands::demo::DemoArgs),
    /// Render simulated Kinect1 frames of a scene into a frame directory.
    Render(commands::render::RenderArgs),
    /// Benchmarks.
    Bench(commands::bench::BenchArgs),
    /// Check a joint trajectory (limits, collisions, singularity, gravity torque) against a scene.
    Validate(commands::validate::ValidateArgs),
    /// Render a segmentation dataset of randomised oil-change scenes (train / held-out).
    Dataset(commands::dataset::DatasetArgs),
    /// Segment a frame directory with the CNN (or the oracle): label PNGs, overlays, IoU.
    Segment(commands::segment::SegmentArgs),
    /// SegICP single-frame pose estimation over a frame directory: pose, error vs truth, time per frame.
    Estimate(commands::estimate::EstimateArgs),
    /// Dense semantic fusion of a frame sequence into a labelled surfel cloud (PLY), TUM trajectory, ATE.
    Fuse(commands::fuse::FuseArgs),
    /// Calibrate the Kinect's IR and RGB cameras (intrinsics, distortion, head mounting) from a target on the arm.
    Calibrate(commands::calibrate::CalibrateArgs),
    /// Seeded physical cap-grasp / funnel-insertion trials in rapier from the true or an offset engine pose.
    Trial(commands::trial::TrialArgs),
    /// Experiment 1 (LabelFusion analog): SegICP vs SegICP-DSR per frame over seeded cluttered scene sweeps.
    Exp1(commands::exp1::Exp1Args),
    /// Combine the shard directories of an experiment (`--shard I/N` runs) and rebuild its report.
    Merge(commands::merge::MergeArgs),
    /// Experiment 2 (cap grasp): engine estimate histories at random placements, physical grasps from each.
    Exp2(commands::exp2::Exp2Args),
    /// Experiment 3 (funnel insertion): insertions from independent looks at random engine placements.
    Exp3(commands::exp3::Exp3Args),
}

fn main() -> std::process::ExitCode {
    // Logs go to stderr; RUST_LOG overrides the default level (e.g. RUST_LOG=debug).
    tracing_subscriber::fmt()
        .with_env_filter(EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info")))
        .with_writer(std::io::stderr)
        .init();
    let result = match Cli::parse().command {
        Command::Demo(args) => commands::demo::run(&args),
        Command::Render(args) => commands::render::run(&args),
        Command::Bench(args) => commands::bench::run(&args),
        Command::Validate(args) => commands::validate::run(&args),
        Command::Dataset(args) => commands::dataset::run(&args),
        Command::Segment(args) => commands::segment::run(&args),
        Command::Estimate(args) => commands::estimate::run(&args),
        Command::Fuse(args) => commands::fuse::run(&args),
        Command::Calibrate(args) => commands::calibrate::run(&args),
        Command::Merge(args) => commands::merge::run(&args),
        Command::Exp1(args) => commands::exp1::run(&args),
        Command::Exp2(args) => commands::exp2::run(&args),
        Command::Exp3(args) => commands::exp3::run(&args),
        Command::Trial(args) => commands::trial::run(&args),
    };
    // One line per error (the context chain joined by ": "), so a user sees what to fix without a backtrace.
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
