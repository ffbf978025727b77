//! `dsr bench ...`: benchmarks, one module per subject.

pub mod ik;
pub mod physics;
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
}

/// Runs `dsr bench`.
pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    match &args.what {
        BenchWhat::Render(a) => render::run(a),
        BenchWhat::Ik(a) => ik::run(a),
        BenchWhat::Physics(a) => physics::run(a),
    }
}
