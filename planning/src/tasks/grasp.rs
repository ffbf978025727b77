//! Cap grasp: from the engine pose, the seated cap's pose from the engine model; pre-grasp above the cap on
//! its axis, straight descent along the axis, close, lift 50 mm, retreat upwards.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use scenes::objects::cap::{cap_mesh, t_cap_grasp, CAP_GRIP_RADIUS_M};
use scenes::objects::t_engine_cap_seated;

use super::plan::{GripperCommand, PlanBuilder, PlannerSettings, TaskPlan};
use crate::arm::Arm;
use crate::collision::{hull_shape, CollisionWorld};
use crate::error::PlanningError;

/// Cap-grasp parameters (documented defaults).
#[derive(Clone, Debug, PartialEq)]
pub struct CapGraspParams {
    /// Pre-grasp height of the TCP above the grasp point along the cap axis (m). Default 0.10 m.
    pub pre_grasp_height_m: f64,
    /// Lift after closing, along the cap axis (m). Default 0.05 m.
    pub lift_m: f64,
    /// Further retreat along the cap axis after the lift (m). Default 0.10 m.
    pub retreat_m: f64,
    /// Rotations of the gripper about the cap axis tried (the cap is round), evenly spaced. Default 24.
    pub yaw_candidates: usize,
    /// Gripper opening on approach (m). Default 0.085 m (fully open).
    pub open_width_m: f64,
    /// Commanded closing width (m): the grip diameter minus 2 mm of squeeze. Default 0.032 m.
    pub close_width_m: f64,
    /// Time allowed for the gripper to close (s). Default 0.6 s.
    pub close_time_s: f64,
}

impl Default for CapGraspParams {
    fn default() -> Self {
        CapGraspParams {
            pre_grasp_height_m: 0.10,
            lift_m: 0.05,
            retreat_m: 0.10,
            yaw_candidates: 24,
            open_width_m: robots::models::GRIPPER_MAX_OPENING_M,
            close_width_m: 2.0 * CAP_GRIP_RADIUS_M - 0.002,
            close_time_s: 0.6,
        }
    }
}

/// A cap-grasp plan and the poses it was built for.
#[derive(Clone, Debug)]
pub struct CapGraspPlan {
    /// The plan (segments: approach, descend, close, lift, retreat).
    pub plan: TaskPlan,
    /// `T_world_cap`: the seated cap (from the engine pose and the engine model).
    pub t_world_cap: Isometry3<f64>,
    /// `T_world_tcp` at the grasp.
    pub t_world_tcp_grasp: Isometry3<f64>,
    /// Arm configuration at the grasp (rad).
    pub q_grasp: Vec<f64>,
    /// Gripper rotation about the cap axis that was used (rad).
    pub yaw_rad: f64,
}

/// `T_world_tcp` grasping a cap at `t_world_cap`: TCP z down the cap axis, rotated `yaw` about it, origin at
/// the middle of the grip.
pub fn tcp_grasp_pose(t_world_cap: &Isometry3<f64>, yaw: f64) -> Isometry3<f64> {
    let flip = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    let g = t_world_cap * t_cap_grasp();
    Isometry3::from_parts(g.translation, g.rotation * flip)
}

/// Plans the cap grasp. `world` holds the scene (table, the engine as obstacle `engine_name`, the seated cap
/// as obstacle `cap_name`, ...);
/// it is cloned per phase: approach and descent keep clear of everything, the closing dwell lets the fingers
/// touch the cap, and from the lift on the cap moves with the TCP (a held body that may touch the engine while
/// its plug leaves the port).
///
/// # Errors
/// [`PlanningError::PlanFailed`] with the last reason when no gripper rotation gives a collision-free plan.
#[allow(clippy::too_many_arguments)]
pub fn plan_cap_grasp(
    arm: &Arm,
    world: &CollisionWorld,
    engine_name: &str,
    cap_name: &str,
    t_world_engine: &Isometry3<f64>,
    q_start: &[f64],
    settings: &PlannerSettings,
    params: &CapGraspParams,
) -> Result<CapGraspPlan, PlanningError> {
    let t_world_cap = t_world_engine * t_engine_cap_seated();
    let axis = t_world_cap.rotation * Vector3::z();
    let t_base_world = arm.t_world_base.inverse();
    // Rank gripper rotations by how far the pre-grasp configuration is from the start.
    let mut ik = crate::ik::IkSolver::new(super::plan::inset_chain(&arm.chain_tcp), settings.ik.clone());
    let mut candidates = Vec::new();
    for i in 0..params.yaw_candidates.max(1) {
        let yaw = 2.0 * PI * i as f64 / params.yaw_candidates.max(1) as f64 - PI;
        let grasp = tcp_grasp_pose(&t_world_cap, yaw);
        let pre = Translation3::from(axis * params.pre_grasp_height_m) * grasp;
        if let Ok(sol) = ik.solve(&(t_base_world * pre), q_start) {
            let cost: f64 = sol.q.iter().zip(q_start).map(|(a, b)| (a - b).abs()).sum();
            candidates.push((cost, yaw, sol.q));
        }
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut last_err =
        PlanningError::PlanFailed { plan: "cap grasp".into(), reason: "no IK solution above the cap".into() };
    for (_, yaw, q_pre) in candidates {
        match build(arm, world, engine_name, cap_name, &t_world_cap, yaw, &q_pre, q_start, settings, params) {
            Ok(p) => return Ok(p),
            Err(e) => last_err = e,
        }
    }
    Err(last_err)
}

#[allow(clippy::too_many_arguments)]
fn build(
    arm: &Arm,
    world: &CollisionWorld,
    engine_name: &str,
    cap_name: &str,
    t_world_cap: &Isometry3<f64>,
    yaw: f64,
    q_pre: &[f64],
    q_start: &[f64],
    settings: &PlannerSettings,
    params: &CapGraspParams,
) -> Result<CapGraspPlan, PlanningError> {
    let axis = t_world_cap.rotation * Vector3::z();
    let t_base_world = arm.t_world_base.inverse();
    let grasp = tcp_grasp_pose(t_world_cap, yaw);
    let up = |h: f64| t_base_world * (Translation3::from(axis * h) * grasp);
    let mut free = world.clone();
    let mut b = PlanBuilder::new("cap grasp", arm, settings, q_start);
    b.gripper(GripperCommand::Open, params.open_width_m);
    b.approach(q_pre, &mut free)?;
    b.line("descend", &up(0.0), &mut free)?;
    let q_grasp = b.q.clone();
    let mut closing = world.clone();
    for prefix in ["left_", "right_"] {
        closing.allow_contact(prefix, cap_name);
    }
    b.gripper(GripperCommand::Close, params.close_width_m);
    b.dwell("close", params.close_time_s, &mut closing)?;
    // From here the cap moves with the hand.
    let mut holding = world.clone();
    let t_tcp_cap = grasp.inverse() * t_world_cap;
    let cap_shape = hull_shape("held:cap", &cap_mesh())?;
    holding.attach_to_tip(&arm.chain_tcp, "held:cap", &t_tcp_cap, cap_shape);
    // The seated cap obstacle is now the held one: nothing collides with its old place.
    holding.allow_contact("", cap_name);
    holding.allow_contact("held:cap", engine_name);
    b.line("lift", &up(params.lift_m), &mut holding)?;
    b.line("retreat", &up(params.lift_m + params.retreat_m), &mut holding)?;
    Ok(CapGraspPlan {
        plan: b.plan,
        t_world_cap: *t_world_cap,
        t_world_tcp_grasp: grasp,
        q_grasp,
        yaw_rad: yaw,
    })
}
