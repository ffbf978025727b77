//! `dsr bench physics`: simulated seconds per wall second of the full arm + gripper + engine scene at 1 kHz
//! (the oil-change scene, arm swaying), rapier3d-f64.

use anyhow::Context;
use clap::{Args, ValueEnum};
use sim::physics::setup::world_from_scene;
use sim::physics::{bench, ArmServo, PhysicsParams, PhysicsWorld, RobotModel};

use super::median;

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

/// How the multibody arm's servos are solved (`sim::physics::ArmServo`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ArmServoChoice {
    /// Implicit joint springs and dampers in the multibody's dynamics (the default).
    Spring,
    /// rapier's joint motors, one solver row each.
    Motor,
}

impl From<ArmServoChoice> for ArmServo {
    fn from(c: ArmServoChoice) -> Self {
        match c {
            ArmServoChoice::Spring => ArmServo::ImplicitSpring,
            ArmServoChoice::Motor => ArmServo::Motor,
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
    /// How the multibody arm's servos are solved (default: `PhysicsParams`'s, the implicit joint springs).
    #[arg(long, value_enum)]
    pub arm_servo: Option<ArmServoChoice>,
    /// Keep the gripper's fingers in the multibody while it is open and idle (`PhysicsParams::finger_sleep`
    /// off), to compare with the default welded fingers.
    #[arg(long)]
    pub no_finger_sleep: bool,
    /// Also run the peers' MuJoCo capsule-arm bench (`../shared/peers/bench_mujoco.py`: the anchor
    /// "for scale", 8-13 µs per step on this machine when it was written) alternating with ours, round by
    /// round, and print the ratio: a statement that does not depend on how fast the machine is this minute.
    #[arg(long)]
    pub peer: bool,
    /// Side-by-side rounds with `--peer` (each: our scene, then the peer's script).
    #[arg(long, default_value_t = 3)]
    pub peer_rounds: usize,
    /// Print JSON instead of a line of text.
    #[arg(long)]
    pub json: bool,
}

/// The anchor: MuJoCo steps the peers' 7-link capsule arm with a box on a table in 8-13 µs here.
const ANCHOR_US: [f64; 2] = [8.0, 13.0];

/// One side-by-side round: our scene's step and the peer's MuJoCo capsule-arm step (µs, medians of each).
#[derive(Debug, serde::Serialize)]
struct PeerRound {
    rapier_us: f64,
    mujoco_anchor_us: f64,
    ratio: f64,
}

/// The side-by-side rounds with the peers' MuJoCo capsule arm and what their median ratio implies.
#[derive(Debug, serde::Serialize)]
struct PeerAnchor {
    script: &'static str,
    mujoco: String,
    rounds: Vec<PeerRound>,
    median_ratio: f64,
    anchor_us: [f64; 2],
    implied_us_at_anchor: [f64; 2],
}

/// Alternates our measurement (a fresh world each round) with the peers' `bench_mujoco.py` (euler, one
/// `nstep` call per run).
fn peer_rounds(
    args: &PhysicsBenchArgs,
    spec: &sim::physics::WorldSpec,
    params: &PhysicsParams,
) -> anyhow::Result<PeerAnchor> {
    let (python, dir) = super::peers::find("bench_mujoco.py", None, None).context(
        "--peer: no peers found (bench_mujoco.py in ../shared/peers and a python with mujoco: $PEERS_HOME/.venv or \
         ~/.cache/segicp-peers/.venv from ../shared/peers/setup.sh)",
    )?;
    let mut rounds = Vec::new();
    let mut mujoco = String::new();
    for _ in 0..args.peer_rounds.max(1) {
        let mut world = PhysicsWorld::new(spec, params.clone())?;
        let ours = bench::measure(&mut world, args.steps, args.repeats)?;
        let peer = super::peers::run_script::<&str>(&python, &dir, "bench_mujoco.py", &[])?;
        mujoco = peer["mujoco"].as_str().unwrap_or("?").to_string();
        let anchor = peer["euler"]["nstep"]["us_per_step_median"]
            .as_f64()
            .context("bench_mujoco.py: no euler.nstep.us_per_step_median in its JSON")?;
        rounds.push(PeerRound {
            rapier_us: ours.us_per_step,
            mujoco_anchor_us: anchor,
            ratio: ours.us_per_step / anchor,
        });
    }
    let m = median(rounds.iter().map(|r| r.ratio).collect());
    Ok(PeerAnchor {
        script: "bench_mujoco.py (euler, nstep)",
        mujoco,
        rounds,
        median_ratio: m,
        anchor_us: ANCHOR_US,
        implied_us_at_anchor: [m * ANCHOR_US[0], m * ANCHOR_US[1]],
    })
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
        arm_servo: args.arm_servo.map_or(defaults.arm_servo, ArmServo::from),
        finger_sleep: defaults.finger_sleep && !args.no_finger_sleep,
        ..defaults
    };
    let mut world = PhysicsWorld::new(&spec, params.clone())?;
    let report = bench::measure(&mut world, args.steps, args.repeats)?;
    #[cfg(feature = "mujoco")]
    let mujoco =
        Some(sim::mujoco::bench::measure(&spec, &PhysicsParams::default(), args.steps, args.repeats)?);
    #[cfg(not(feature = "mujoco"))]
    let mujoco: Option<bench::PhysicsBenchReport> = None;
    // rapier's real-time factor over MuJoCo's: above 1, rapier is faster.
    let ratio = mujoco.as_ref().map(|m| report.realtime_factor / m.realtime_factor);
    let peer = if args.peer { Some(peer_rounds(args, &spec, &params)?) } else { None };
    if args.json {
        // One object: rapier's fields, MuJoCo's on the same scene when the feature is built, the peer anchor.
        let mut out = serde_json::to_value(&report)?;
        if let Some(obj) = out.as_object_mut() {
            if let Some(m) = &mujoco {
                obj.insert("mujoco".into(), serde_json::to_value(m)?);
                obj.insert("rapier_over_mujoco".into(), serde_json::json!(ratio));
            }
            if let Some(p) = &peer {
                obj.insert("peer_anchor".into(), serde_json::to_value(p)?);
            }
        }
        println!("{out}");
        return Ok(());
    }
    println!(
        "{}: {:.1} us/step, {:.0} steps/s, {:.1}x real time at {} Hz ({} bodies, {} contact pairs, {} objects awake, fingers {})",
        report.engine,
        report.us_per_step,
        report.steps_per_s,
        report.realtime_factor,
        (1.0 / report.dt_s).round(),
        report.bodies,
        report.contact_pairs,
        report.awake_objects,
        if report.fingers_asleep { "asleep (gripper open and idle; --no-finger-sleep keeps them)" } else { "awake" }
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
    if let Some(p) = &peer {
        println!("side by side with the peers' MuJoCo {} capsule arm ({}):", p.mujoco, p.script);
        println!("{:>6} {:>16} {:>22} {:>8}", "round", "rapier us/step", "MuJoCo anchor us/step", "ratio");
        for (i, r) in p.rounds.iter().enumerate() {
            println!("{:>6} {:>16.1} {:>22.2} {:>8.2}", i + 1, r.rapier_us, r.mujoco_anchor_us, r.ratio);
        }
        let [lo, hi] = p.implied_us_at_anchor;
        println!(
            "median ratio {:.2}: at the issue's anchor ({:.0}-{:.0} us per MuJoCo step here) the scene's step \
             would be {lo:.1}-{hi:.1} us, {:.0}-{:.0}x real time (bar: 50x, 20 us)",
            p.median_ratio,
            ANCHOR_US[0],
            ANCHOR_US[1],
            1e3 / hi,
            1e3 / lo
        );
    }
    Ok(())
}
