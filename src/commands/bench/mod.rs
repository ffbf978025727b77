//! `dsr bench ...`: benchmarks, one module per subject.

pub mod fusion;
pub mod icp;
pub mod ik;
mod machine;
mod peers;
pub mod physics;
pub mod pipeline;
pub mod render;

use clap::{Args, Subcommand};

/// Arguments of `dsr bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    what: BenchWhat,
}

#[derive(Debug, Subcommand)]
enum BenchWhat {
    /// Renderer and Kinect simulator throughput (comparable with Open3D's RaycastingScene).
    Render(render::RenderBenchArgs),
    /// Physics throughput: simulated seconds per wall second of the arm + gripper + engine scene at 1 kHz.
    Physics(physics::PhysicsBenchArgs),
    /// Differential IK step and full pose IK (comparable with Drake's DoDifferentialInverseKinematics).
    Ik(ik::IkBenchArgs),
    /// Dense semantic fusion per stage and frames/s at 640x480 on a rendered head sweep (30 Hz bar).
    Fusion(fusion::FusionBenchArgs),
    /// ICP and SegICP per-stage timings, pruned vs unpruned, Open3D side by side (`--open3d`).
    Icp(icp::IcpBenchArgs),
    /// Per-stage timings of the whole loop and the SegICP-DSR perception loop's frame rate (10 Hz bar).
    Pipeline(pipeline::PipelineBenchArgs),
}

/// Runs `dsr bench`; afterwards a line on stderr says how busy the machine was meanwhile (stdout keeps only
/// the table, or the one JSON object of `--json`).
pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let probe = machine::MachineProbe::start();
    let out = run_one(args);
    if let Some(line) = probe.finish() {
        eprintln!("{line}");
    }
    out
}

fn run_one(args: &BenchArgs) -> anyhow::Result<()> {
    match &args.what {
        BenchWhat::Render(a) => render::run(a),
        BenchWhat::Ik(a) => ik::run(a),
        BenchWhat::Fusion(a) => fusion::run(a),
        BenchWhat::Icp(a) => icp::run(a),
        BenchWhat::Pipeline(a) => pipeline::run(a),
        BenchWhat::Physics(a) => physics::run(a),
    }
}

/// Median of `v` (mean of the two middle values for an even count); 0 for none. Shared by the benches.
pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
