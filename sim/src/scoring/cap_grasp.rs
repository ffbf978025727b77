//! Cap grasp verdict: the cap at least 30 mm above its seat and held between both pads.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use super::backend::ScoredWorld;
use super::monitor::{TrialMonitor, CONTACT_NOISE_N};
use crate::physics::world::OwnerKind;
use crate::physics::PhysicsError;

/// Lift above the seat that counts as "removed" (m).
pub const CAP_LIFT_SUCCESS_M: f64 = 0.030;
/// Finger–engine force that counts as grasping the port assembly (N).
pub const PORT_ASSEMBLY_FORCE_N: f64 = 2.0;
/// Arm–anything force that counts as a collision (N).
pub const COLLISION_FORCE_N: f64 = 5.0;

/// Why a cap grasp failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CapGraspFailure {
    /// The fingers closed without holding the cap, which stayed (near) its seat.
    Missed,
    /// The fingers closed on the port assembly (the filler neck) rather than (only) the cap.
    GraspedPortAssembly,
    /// The cap came up with the gripper but is no longer held.
    Dropped,
    /// The arm (a non-finger link) hit something.
    Collision,
}

/// The verdict with the state it rests on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CapGraspScore {
    /// Cap up and between the pads.
    pub success: bool,
    /// Why not, when not.
    pub failure: Option<CapGraspFailure>,
    /// Height of the cap frame above its seat (m).
    pub lift_m: f64,
    /// Both pads touch the cap now.
    pub held_by_pads: bool,
    /// Normal force of each pad on the cap now (N).
    pub pad_forces_n: Vec<f64>,
}

/// Scores the cap grasp at the end of a trial. `t_world_seat`: where the cap sat at the start (its seated
/// pose).
pub fn score_cap_grasp<W: ScoredWorld + ?Sized>(
    world: &W,
    monitor: &TrialMonitor,
    t_world_seat: &Isometry3<f64>,
) -> Result<CapGraspScore, PhysicsError> {
    let cap = world.object_pose(&monitor.object)?;
    let lift = cap.translation.z - t_world_seat.translation.z;
    let pads: Vec<usize> = world
        .owners()
        .iter()
        .enumerate()
        .filter(|(_, o)| matches!(o.kind, OwnerKind::Robot { pad: true, .. }))
        .map(|(i, _)| i)
        .collect();
    let pad_forces: Vec<f64> =
        pads.iter().map(|&p| world.contact_force_now(p, monitor.object_owner())).collect();
    let held = !pad_forces.is_empty() && pad_forces.iter().all(|&f| f > CONTACT_NOISE_N);
    let success = held && lift >= CAP_LIFT_SUCCESS_M;
    let failure = if success {
        None
    } else if monitor.peak_finger_engine_n > PORT_ASSEMBLY_FORCE_N {
        Some(CapGraspFailure::GraspedPortAssembly)
    } else if monitor.peak_arm_collision_n > COLLISION_FORCE_N {
        Some(CapGraspFailure::Collision)
    } else if monitor.max_lift_m >= CAP_LIFT_SUCCESS_M {
        Some(CapGraspFailure::Dropped)
    } else {
        Some(CapGraspFailure::Missed)
    };
    Ok(CapGraspScore { success, failure, lift_m: lift, held_by_pads: held, pad_forces_n: pad_forces })
}
