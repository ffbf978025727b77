//! `dsr bench physics`: simulated seconds per wall second of the full arm + gripper + engine scene at 1 kHz
//! (the oil-change scene, arm swaying), rapier3d-f64.

use anyhow::Context;
use clap::{Args, ValueEnum};
use sim::physics::setup::world_from_scene;
use sim::physics::{bench, PhysicsParams, PhysicsWorld, RobotModel};

/// How the robot's joints are built in rapier (`sim::physics::RobotModel`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RobotModelChoice {
    /// One reduced-coordinate multibody (the default).
    Multibody,
    /// Rigid bodies linked by impulse joints.
    Impulse,
    /// The arm on impulse joints, the fingers as a multibody rooted at the hand.
    ImpulseArm,
}

impl From<RobotModelChoice> for RobotModel {
    fn from(c: RobotModelChoice) -> Self {
        match c {
            RobotModelChoice::Multibody => RobotModel::Multibody,
            RobotModelChoice::Impulse => RobotModel::ImpulseJoints,
            RobotModelChoice::ImpulseArm => RobotModel::ImpulseArm,
        }
    }
}

/// Arguments of `dsr bench physics`.
#[derive(Debug, Args)]
pub struct PhysicsBenchArgs {
    /// Scene name or file.
    #[arg(long, default_value = "oil_change")]
    pub scene: String,
    /// Scene seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Steps per timed run.
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// Timed runs (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Leave the scene's objects out (the robot and the floor only), to see the robot's own cost.
    #[arg(long)]
    pub robot_only: bool,
    /// Solver substeps per step (default: `PhysicsParams`'s).
    #[arg(long)]
    pub substeps: Option<usize>,
    /// PGS sweeps per substep (default: `PhysicsParams`'s).
    #[arg(long)]
    pub pgs_sweeps: Option<usize>,
    /// Robot joints as one multibody or as impulse joints (default: `PhysicsParams`'s).
    #[arg(long, value_enum)]
    pub robot_model: Option<RobotModelChoice>,
    /// Print JSON instead of a line of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs the benchmark.
pub fn run(args: &PhysicsBenchArgs) -> anyhow::Result<()> {
    let system = robots::models::system();
    let scene = scenes::Scene::resolve(&args.scene).with_context(|| format!("scene '{}'", args.scene))?;
    let instance = scene.instantiate(args.seed)?;
    let mut spec = world_from_scene(&system, &instance, &[0.0, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0])?;
    if args.robot_only {
        spec.objects.clear();
    }
    let defaults = PhysicsParams::default();
    let params = PhysicsParams {
        solver_iterations: args.substeps.unwrap_or(defaults.solver_iterations),
        pgs_iterations: args.pgs_sweeps.unwrap_or(defaults.pgs_iterations),
        robot_model: args.robot_model.map_or(defaults.robot_model, RobotModel::from),
        ..defaults
    };
    let mut world = PhysicsWorld::new(&spec, params)?;
    let report = bench::measure(&mut world, args.steps, args.repeats)?;
    #[cfg(feature = "mujoco")]
    let mujoco =
        Some(sim::mujoco::bench::measure(&spec, &PhysicsParams::default(), args.steps, args.repeats)?);
    #[cfg(not(feature = "mujoco"))]
    let mujoco: Option<bench::PhysicsBenchReport> = None;
    // rapier's real-time factor over MuJoCo's: above 1, rapier is faster.
    let ratio = mujoco.as_ref().map(|m| report.realtime_factor / m.realtime_factor);
    if args.json {
        // One object: rapier's fields, and MuJoCo's beside them when the feature is built.
        let mut out = serde_json::to_value(&report)?;
        if let (Some(m), Some(obj)) = (&mujoco, out.as_object_mut()) {
            obj.insert("mujoco".into(), serde_json::to_value(m)?);
            obj.insert("rapier_over_mujoco".into(), serde_json::json!(ratio));
        }
        println!("{out}");
        return Ok(());
    }
    println!(
        "{}: {:.1} us/step, {:.0} steps/s, {:.1}x real time at {} Hz ({} bodies, {} contact pairs, {} objects awake)",
        report.engine,
        report.us_per_step,
        report.steps_per_s,
        report.realtime_factor,
        (1.0 / report.dt_s).round(),
        report.bodies,
        report.contact_pairs,
        report.awake_objects
    );
    if let (Some(m), Some(ratio)) = (&mujoco, ratio) {
        println!(
            "{}: {:.1} us/step, {:.0} steps/s, {:.1}x real time at {} Hz ({} bodies, {} contact pairs)",
            m.engine,
            m.us_per_step,
            m.steps_per_s,
            m.realtime_factor,
            (1.0 / m.dt_s).round(),
            m.bodies,
            m.contact_pairs
        );
        println!("rapier / mujoco real-time factor: {ratio:.2}");
    }
    Ok(())
}
