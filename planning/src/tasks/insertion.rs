//! Funnel insertion: the funnel is held with a known in-hand pose (attached at the start, as if grasped in an
//! earlier scripted step); the tip approaches above the engine's fill port on the port axis, then descends
//! along the axis until it is `insertion_depth_m` (21 mm) inside the port, and the hand holds it there.

use std::f64::consts::{FRAC_PI_4, PI};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use scenes::objects::funnel::{funnel_mesh, t_funnel_grasp};
use scenes::objects::{t_engine_port, t_funnel_tip};

use super::plan::{PlanBuilder, PlannerSettings, TaskPlan};
use crate::arm::Arm;
use crate::collision::{hull_shape, CollisionWorld};
use crate::error::PlanningError;

/// The in-hand pose `T_tcp_funnel` of a side grasp on the collar: the pads close across the collar (along TCP
/// y), the collar's middle (`t_funnel_grasp`) is at the TCP, and the funnel axis (its z, towards the tip) lies
/// in the TCP x–z plane at `phi` from the approach axis (TCP z): (sin φ, 0, cos φ). φ = 90° holds the funnel
/// square to the fingers; smaller angles tilt the hand up, away from the engine, while the funnel hangs
/// straight down.
pub fn t_tcp_funnel(phi: f64) -> Isometry3<f64> {
    let r = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), phi);
    Isometry3::from_parts(Translation3::identity(), r) * t_funnel_grasp().inverse()
}

/// The default in-hand pose: [`t_tcp_funnel`] at φ = 45° (hand 45° above horizontal when inserting).
pub fn default_t_tcp_funnel() -> Isometry3<f64> {
    t_tcp_funnel(FRAC_PI_4)
}

/// Insertion parameters (documented defaults).
#[derive(Clone, Debug, PartialEq)]
pub struct InsertionParams {
    /// `T_tcp_funnel`, the in-hand pose. Default [`default_t_tcp_funnel`].
    pub t_tcp_funnel: Isometry3<f64>,
    /// Height of the tip above the port rim on approach, along the port axis (m). Default 0.10 m.
    pub approach_height_m: f64,
    /// Final depth of the tip below the rim along the port axis (m). Default 0.021 m.
    pub insertion_depth_m: f64,
    /// Rotations about the port axis tried (the funnel is round). Default 24.
    pub yaw_candidates: usize,
    /// Time to hold at the bottom (s). Default 0.5 s.
    pub hold_s: f64,
}

impl Default for InsertionParams {
    fn default() -> Self {
        InsertionParams {
            t_tcp_funnel: default_t_tcp_funnel(),
            approach_height_m: 0.10,
            insertion_depth_m: 0.021,
            yaw_candidates: 24,
            hold_s: 0.5,
        }
    }
}

/// An insertion plan and its poses.
#[derive(Clone, Debug)]
pub struct InsertionPlan {
    /// The plan (segments: approach, insert, hold). The gripper stays closed on the funnel throughout.
    pub plan: TaskPlan,
    /// `T_world_port`.
    pub t_world_port: Isometry3<f64>,
    /// Planned `T_world_tip` at the bottom of the insertion.
    pub t_world_tip_inserted: Isometry3<f64>,
    /// Arm configuration at the bottom (rad).
    pub q_inserted: Vec<f64>,
    /// Rotation about the port axis used (rad).
    pub yaw_rad: f64,
}

/// `T_world_tip` with the tip `depth` below the port rim on its axis, tip z pointing into the port, rotated
/// `yaw` about the axis.
pub fn tip_pose(t_world_port: &Isometry3<f64>, depth: f64, yaw: f64) -> Isometry3<f64> {
    let flip = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    t_world_port * Isometry3::from_parts(Translation3::new(0.0, 0.0, -depth), flip)
}

/// The fallback seed of the IK above the port: the ready posture ([`crate::arm::Q_READY`], elbow up, tool
/// down) with the base joint turned towards `p_base_target` (the port in the arm base frame, m). The iiwa is
/// redundant, so each pose above the port has a one-parameter family of solutions (the elbow's swing) plus
/// wrist branches; LM from the start lands on whichever branch is nearest to it, which for a hand held nearly
/// level and pointing away from the robot can be a folded posture whose joint move sweeps the forearm past the
/// head's Kinect. The elbow-up seed finds the branch a person would pick.
pub(crate) fn fallback_seed_towards(p_base_target: &Vector3<f64>) -> Vec<f64> {
    let mut ready = crate::arm::Q_READY.to_vec();
    ready[0] = p_base_target.y.atan2(p_base_target.x);
    ready
}

/// Plans the insertion. `world` holds the scene *without* the funnel (it is in the hand); the held funnel is
/// added as a robot body and may touch the engine (`engine_name`) only during the final descent.
///
/// # Errors
/// [`PlanningError::PlanFailed`] with the last reason when no rotation about the port axis works.
pub fn plan_funnel_insertion(
    arm: &Arm,
    world: &CollisionWorld,
    engine_name: &str,
    t_world_engine: &Isometry3<f64>,
    q_start: &[f64],
    settings: &PlannerSettings,
    params: &InsertionParams,
) -> Result<InsertionPlan, PlanningError> {
    let t_world_port = t_world_engine * t_engine_port();
    let t_tcp_tip = params.t_tcp_funnel * t_funnel_tip();
    let t_base_world = arm.t_world_base.inverse();
    let mut held = world.clone();
    held.attach_to_tip(
        &arm.chain_tcp,
        "held:funnel",
        &params.t_tcp_funnel,
        hull_shape("held:funnel", &funnel_mesh())?,
    );
    let mut ik = crate::ik::IkSolver::new(super::plan::inset_chain(&arm.chain_tcp), settings.ik.clone());
    // The plan from the pose above the port at rotation `yaw` about the port axis (IK answer `q_above`).
    let plan_from = |yaw: f64, q_above: &[f64]| {
        let mut free = held.clone();
        let mut b = PlanBuilder::new("funnel insertion", arm, settings, q_start);
        b.approach(q_above, &mut free)?;
        let mut inserting = held.clone();
        inserting.allow_contact("held:funnel", engine_name);
        let tip_goal = tip_pose(&t_world_port, params.insertion_depth_m, yaw);
        b.line("insert", &(t_base_world * tip_goal * t_tcp_tip.inverse()), &mut inserting)?;
        b.dwell("hold", params.hold_s, &mut inserting)?;
        Ok::<_, PlanningError>(InsertionPlan {
            q_inserted: b.q.clone(),
            plan: b.plan,
            t_world_port,
            t_world_tip_inserted: tip_goal,
            yaw_rad: yaw,
        })
    };
    let mut last_err = PlanningError::PlanFailed {
        plan: "funnel insertion".into(),
        reason: "no IK solution above the port".into(),
    };
    // The IK above the port is seeded from the start configuration first; only when none of its answers gives
    // a collision-free plan is it seeded again from the elbow-up ready posture turned towards the port (see
    // [`fallback_seed_towards`]). A fallback, not a second candidate set: where the start seed plans, the plan
    // stays the one it gives.
    let p_base_port = t_base_world * nalgebra::Point3::from(t_world_port.translation.vector);
    let seeds = [q_start.to_vec(), fallback_seed_towards(&p_base_port.coords)];
    for seed in &seeds {
        let mut candidates = Vec::new();
        for i in 0..params.yaw_candidates.max(1) {
            let yaw = 2.0 * PI * i as f64 / params.yaw_candidates.max(1) as f64 - PI;
            let above = tip_pose(&t_world_port, -params.approach_height_m, yaw) * t_tcp_tip.inverse();
            if let Ok(sol) = ik.solve(&(t_base_world * above), seed) {
                let cost: f64 = sol.q.iter().zip(q_start).map(|(a, b)| (a - b).abs()).sum();
                candidates.push((cost, yaw, sol.q));
            }
        }
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (_, yaw, q_above) in candidates {
            match plan_from(yaw, &q_above) {
                Ok(p) => return Ok(p),
                Err(e) => last_err = e,
            }
        }
    }
    Err(last_err)
}
