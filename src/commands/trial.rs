//! `dsr trial`: seeded physical cap-grasp and funnel-insertion trials in rapier, planned from the true engine
//! pose (oracle) or from the truth displaced by a given offset, scored from the physics state.
//!
//! Trial `i` uses seed `seed + i`: with `--placement random` the engine goes to a seeded random pose within
//! reach (the task-only scene: table, engine with its cap, funnel); with `--placement scene` every trial uses
//! the scene instance of that seed as it is. Each trial is one [`TrialResult`] JSON line in
//! `OUT/results.jsonl`.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use nalgebra::Vector3;
use scenes::{ObjectClass, Scene, SceneInstance};
use sim::physics::PhysicsParams;
use sim::scoring::{NamedPose, TaskKind, TrialInputs, TrialOutcome, TrialResult};

use crate::commands::bench::physics::{ArmServoChoice, RobotModelChoice};
use crate::pipeline::trial::{
    cap_grasp_trial_with, funnel_insertion_trial_with, offset_pose, random_placement_instance,
};

/// Which tasks to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TaskChoice {
    /// Cap grasps only.
    Grasp,
    /// Funnel insertions only.
    Insert,
    /// Both, one of each per trial.
    Both,
}

/// Where the engine is in each trial.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PlacementChoice {
    /// A seeded random pose within reach (task objects only).
    Random,
    /// The scene instance's own placement.
    Scene,
}

/// Arguments of `dsr trial`.
#[derive(Debug, Args)]
pub struct TrialArgs {
    /// Scene name (builtin) or scene TOML file.
    #[arg(long, default_value = "oil_change")]
    pub scene: String,
    /// Tasks to run.
    #[arg(long, value_enum, default_value_t = TaskChoice::Both)]
    pub task: TaskChoice,
    /// Number of trials (per task).
    #[arg(long, short = 'n', default_value_t = 1)]
    pub trials: usize,
    /// Seed of the first trial; trial i uses seed + i.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Engine placement per trial.
    #[arg(long, value_enum, default_value_t = PlacementChoice::Random)]
    pub placement: PlacementChoice,
    /// Offset of the planner's engine pose from the truth, world frame, mm: `X,Y,Z`.
    #[arg(long, value_delimiter = ',', num_args = 3, default_values_t = [0.0, 0.0, 0.0], allow_hyphen_values = true)]
    pub offset_mm: Vec<f64>,
    /// Rotation of the planner's engine pose about world z through the engine origin, degrees.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub offset_deg: f64,
    /// Output directory (results.jsonl).
    #[arg(long, default_value = "out/trial")]
    pub out: PathBuf,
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
    /// Print the JSON lines instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// One trial's instance: the scene and the true engine pose.
fn trial_instance(scene: &Scene, placement: PlacementChoice, seed: u64) -> anyhow::Result<SceneInstance> {
    match placement {
        PlacementChoice::Scene => {
            scene.instantiate(seed).with_context(|| format!("instantiating {} (seed {seed})", scene.name))
        }
        PlacementChoice::Random => random_placement_instance(scene, seed),
    }
}

/// Runs the trials.
pub fn run(args: &TrialArgs) -> anyhow::Result<()> {
    let scene = Scene::resolve(&args.scene).with_context(|| format!("scene '{}'", args.scene))?;
    let offset_m = Vector3::new(args.offset_mm[0], args.offset_mm[1], args.offset_mm[2]) * 1e-3;
    let yaw = args.offset_deg.to_radians();
    let oracle = offset_m.norm() == 0.0 && yaw == 0.0;
    let source = if oracle {
        "ground_truth".to_string()
    } else {
        format!(
            "perturbed({:+.1},{:+.1},{:+.1} mm, {:+.2} deg)",
            args.offset_mm[0], args.offset_mm[1], args.offset_mm[2], args.offset_deg
        )
    };
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let path = args.out.join("results.jsonl");
    let mut file = std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?;
    let defaults = PhysicsParams::default();
    let params = PhysicsParams {
        robot_model: args.robot_model.map_or(defaults.robot_model, Into::into),
        arm_servo: args.arm_servo.map_or(defaults.arm_servo, Into::into),
        finger_sleep: defaults.finger_sleep && !args.no_finger_sleep,
        ..defaults
    };
    let tasks: &[TaskKind] = match args.task {
        TaskChoice::Grasp => &[TaskKind::CapGrasp],
        TaskChoice::Insert => &[TaskKind::FunnelInsertion],
        TaskChoice::Both => &[TaskKind::CapGrasp, TaskKind::FunnelInsertion],
    };
    if !args.json {
        println!(
            "{:>4} {:>6} {:>17} {:>8} {:>22} {:>9} {:>7} {:>9} {:>9} {:>7} {:>7}",
            "#",
            "seed",
            "task",
            "outcome",
            "failure",
            "metric mm",
            "slip mm",
            "peak N",
            "eng mm",
            "eng deg",
            "wall s"
        );
    }
    let mut successes = vec![0usize; tasks.len()];
    let mut modes: std::collections::BTreeMap<(usize, String), usize> = Default::default();
    let mut max_slip_mm = 0.0f64;
    let mut sim_s = 0.0;
    let mut wall_s = 0.0;
    for i in 0..args.trials {
        let seed = args.seed + i as u64;
        let inst = trial_instance(&scene, args.placement, seed)?;
        let t_true =
            inst.first_of_class(ObjectClass::Engine).context("the scene has no engine")?.t_world_object;
        let t_est = offset_pose(&t_true, &offset_m, yaw);
        let poses = vec![
            NamedPose { name: "T_world_engine".into(), pose: t_est, source: source.clone() },
            NamedPose { name: "T_world_engine_true".into(), pose: t_true, source: "ground_truth".into() },
        ];
        for (k, task) in tasks.iter().enumerate() {
            let inputs = TrialInputs {
                scene: inst.name.clone(),
                seed,
                poses: poses.clone(),
                engine: "rapier3d-f64 0.36".into(),
                grip_force_n: params.grip_force_n,
                dt_s: params.dt,
            };
            let (result, metric_mm, slip_mm) = match task {
                TaskKind::CapGrasp => {
                    let d = cap_grasp_trial_with(&inst, &t_est, &source, &params)?;
                    let r = TrialResult {
                        task: *task,
                        inputs,
                        outcome: if d.trial.success { TrialOutcome::Success } else { TrialOutcome::Failure },
                        failure_mode: d.trial.failure.clone().map(|f| snake(&f)),
                        peak_contact_force_n: d.peak_contact_force_n,
                        engine_displacement_m: d.engine_shift_mm * 1e-3,
                        engine_rotation_rad: d.engine_rotation_deg.to_radians(),
                        details: serde_json::to_value(&d)?,
                        sim_time_s: d.trial.sim_s,
                        wall_time_s: d.trial.wall_s,
                    };
                    (r, d.trial.lift_mm, None)
                }
                TaskKind::FunnelInsertion => {
                    let f = funnel_insertion_trial_with(&inst, &t_est, &source, &params)?;
                    let r = TrialResult {
                        task: *task,
                        inputs,
                        outcome: if f.success { TrialOutcome::Success } else { TrialOutcome::Failure },
                        failure_mode: f.failure.clone(),
                        peak_contact_force_n: f.peak_contact_force_n,
                        engine_displacement_m: f.engine_shift_mm * 1e-3,
                        engine_rotation_rad: f.engine_rotation_deg.to_radians(),
                        details: serde_json::to_value(&f)?,
                        sim_time_s: f.sim_s,
                        wall_time_s: f.wall_s,
                    };
                    (r, f.tip_depth_mm, f.planned.then_some(f.slip_in_hand_mm))
                }
            };
            if result.outcome == TrialOutcome::Success {
                successes[k] += 1;
            }
            if let Some(m) = &result.failure_mode {
                *modes.entry((k, short(m).to_string())).or_default() += 1;
            }
            if let Some(s) = slip_mm {
                max_slip_mm = max_slip_mm.max(s);
            }
            sim_s += result.sim_time_s;
            wall_s += result.wall_time_s;
            let line = result.to_json_line();
            writeln!(file, "{line}").with_context(|| format!("writing {}", path.display()))?;
            if args.json {
                println!("{line}");
            } else {
                println!(
                    "{:>4} {:>6} {:>17} {:>8} {:>22} {:>9.2} {:>7} {:>9.1} {:>9.3} {:>7.3} {:>7.1}",
                    i,
                    seed,
                    sim::scoring::trial::mode_name(task),
                    if result.outcome == TrialOutcome::Success { "success" } else { "failure" },
                    result.failure_mode.as_deref().map(short).unwrap_or("-"),
                    metric_mm,
                    slip_mm.map_or("-".to_string(), |s| format!("{s:.2}")),
                    result.peak_contact_force_n,
                    result.engine_displacement_m * 1e3,
                    result.engine_rotation_rad.to_degrees(),
                    result.wall_time_s
                );
            }
        }
    }
    if !args.json {
        for (k, task) in tasks.iter().enumerate() {
            println!(
                "{}: {}/{} succeeded (planner pose: {source})",
                sim::scoring::trial::mode_name(task),
                successes[k],
                args.trials
            );
            for ((kk, mode), count) in &modes {
                if *kk == k {
                    println!("  {mode}: {count}");
                }
            }
        }
        if tasks.contains(&TaskKind::FunnelInsertion) {
            println!("largest funnel motion in the hand over the insertions: {max_slip_mm:.2} mm");
        }
        println!(
            "simulated {sim_s:.1} s in {wall_s:.1} s wall ({:.1}x real time incl. planning); {}",
            sim_s / wall_s.max(1e-9),
            path.display()
        );
        println!("metric: cap lift above its seat (grasp), tip depth below the rim (insertion)");
    }
    Ok(())
}

/// `GraspedPortAssembly` → `grasped_port_assembly`; planning errors pass through.
fn snake(mode: &str) -> String {
    if mode.contains(' ') || mode.contains(':') {
        return mode.to_string();
    }
    let mut out = String::new();
    for (i, ch) in mode.chars().enumerate() {
        if ch.is_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.extend(ch.to_lowercase());
        } else {
            out.push(ch);
        }
    }
    out
}

/// A failure mode short enough for the table.
fn short(mode: &str) -> &str {
    if mode.starts_with("planning") {
        "planning failed"
    } else {
        mode
    }
}
