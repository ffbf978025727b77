//! Physical trials: plan from an *estimated* pose, execute in the rapier world, score from the physics state.
//!
//! The planner sees only the estimate; the physics world is built from the scene instance's truth, so an
//! estimation error becomes a physical miss, exactly as on the real robot.

use std::time::Instant;

use anyhow::Context;
use nalgebra::Isometry3;
use planning::arm::Arm;
use planning::collision::{world_from_scene, ObstacleModel};
use planning::tasks::{plan_cap_grasp, CapGraspParams, GripperCommand, PlannerSettings, TaskPlan};
use robots::models::{system, GRIPPER_MAX_OPENING_M};
use scenes::SceneInstance;
use serde::Serialize;
use sim::physics::{
    ControlPlan, GripperAction, GripperEvent, JointKnot, JointPath, PhysicsParams, PhysicsWorld,
};
use sim::scoring::{score_cap_grasp, TrialMonitor};

use super::capture::ARM_Q_PARKED;

/// The outcome of one physical cap-grasp trial.
#[derive(Clone, Debug, Serialize)]
pub struct CapGraspTrial {
    /// Which estimate the plan used (method name, or "truth (oracle)").
    pub pose_source: String,
    /// Planned at all? (`false`: the planner found no collision-free plan for the estimate.)
    pub planned: bool,
    /// Success from the physics state (cap ≥ 30 mm above its seat, held between the pads).
    pub success: bool,
    /// Named failure mode, or the planning error.
    pub failure: Option<String>,
    /// Cap lift above its seat at the end, mm.
    pub lift_mm: f64,
    /// Simulated seconds.
    pub sim_s: f64,
    /// Wall time of planning + physics, s.
    pub wall_s: f64,
}

/// Converts a planning task plan into the physics controller's input.
pub fn control_plan(plan: &TaskPlan) -> ControlPlan {
    let traj = &plan.trajectory;
    let knots = traj
        .points
        .iter()
        .map(|p| JointKnot {
            time_s: p.time_s,
            positions: p.positions.clone(),
            velocities: p.velocities.clone().unwrap_or_else(|| vec![0.0; p.positions.len()]),
        })
        .collect();
    let gripper = plan
        .gripper_events
        .iter()
        .map(|e| GripperEvent {
            time_s: e.time_s,
            action: match e.command {
                GripperCommand::Open => GripperAction::Open,
                GripperCommand::Close => GripperAction::Close,
            },
        })
        .collect();
    ControlPlan { arm: JointPath { joint_names: traj.joint_names.clone(), knots }, gripper }
}

/// Plans a cap grasp from `t_world_engine_estimate` and runs it in physics on the true scene.
pub fn cap_grasp_trial(
    inst: &SceneInstance,
    t_world_engine_estimate: &Isometry3<f64>,
    pose_source: &str,
) -> anyhow::Result<CapGraspTrial> {
    let t0 = Instant::now();
    let r = &inst.robot;
    let q_start = r.arm_q.unwrap_or(ARM_Q_PARKED);
    let arm = Arm::iiwa(r.t_world_base, [r.head_pan, r.head_tilt], GRIPPER_MAX_OPENING_M)?;
    let obstacles =
        world_from_scene(arm.collision.clone(), arm.t_world_base, inst, ObstacleModel::ExactEngine, &[])?;
    let settings = PlannerSettings::for_arm(&arm);
    let plan = plan_cap_grasp(
        &arm,
        &obstacles,
        "engine",
        "cap",
        t_world_engine_estimate,
        &q_start,
        &settings,
        &CapGraspParams::default(),
    );
    let plan = match plan {
        Ok(p) => p,
        Err(e) => {
            return Ok(CapGraspTrial {
                pose_source: pose_source.into(),
                planned: false,
                success: false,
                failure: Some(format!("planning: {e}")),
                lift_mm: 0.0,
                sim_s: 0.0,
                wall_s: t0.elapsed().as_secs_f64(),
            })
        }
    };
    let sys = system();
    let spec = sim::physics::setup::world_from_scene(&sys, inst, &ARM_Q_PARKED)
        .context("building the physics world")?;
    let mut world =
        PhysicsWorld::new(&spec, PhysicsParams::default()).context("creating the physics world")?;
    world.set_plan(control_plan(&plan.plan)).context("loading the plan")?;
    let mut monitor = TrialMonitor::new(&world, "cap", "engine")?;
    monitor.run_plan(&mut world, 0.5, None);
    let cap = inst.object("cap").context("the scene has no cap")?;
    let score = score_cap_grasp(&world, &monitor, &cap.t_world_object)?;
    Ok(CapGraspTrial {
        pose_source: pose_source.into(),
        planned: true,
        success: score.success,
        failure: score.failure.map(|f| format!("{f:?}")),
        lift_mm: score.lift_m * 1e3,
        sim_s: world.time_s(),
        wall_s: t0.elapsed().as_secs_f64(),
    })
}
