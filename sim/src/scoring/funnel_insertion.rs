//! Funnel insertion verdict: the tip inside the fill port (below the rim by the full travel, within the port
//! radius) with the engine still where it was (< 2 mm, < 1°).

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use super::backend::ScoredWorld;
use super::monitor::TrialMonitor;
use crate::physics::PhysicsError;

/// Travel of the tip below the rim required (m): the paper's 2.1 cm.
pub const INSERTION_TRAVEL_M: f64 = 0.021;
/// Engine displacement allowed (m).
pub const ENGINE_MAX_SHIFT_M: f64 = 0.002;
/// Engine rotation allowed (rad).
pub const ENGINE_MAX_ROTATION_RAD: f64 = 1.0 * std::f64::consts::PI / 180.0;
/// Change of the funnel's pose in the gripper that counts as slipped (m).
pub const FUNNEL_SLIP_M: f64 = 0.003;
/// Depth below the rim plane (m) the tip must pass to count as having entered: contact compliance lets a tip
/// resting on the rim sit a fraction of a millimetre below it.
pub const TIP_ENTRY_M: f64 = 0.001;
/// Funnel–engine force that counts as a rim collision when the tip never entered (N).
pub const RIM_FORCE_N: f64 = 2.0;

/// Why an insertion failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FunnelFailure {
    /// The tip came down on the rim (or the neck) and did not enter.
    RimCollision,
    /// The engine moved more than 2 mm or 1°.
    EnginePushed,
    /// The funnel moved in the hand (slipped or was pushed back between the pads).
    SlippedInHand,
    /// The tip is not in the port for another reason (stopped short, went past).
    Missed,
}

/// The verdict with the state it rests on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FunnelScore {
    /// Tip inside the port, engine in place.
    pub success: bool,
    /// Why not, when not.
    pub failure: Option<FunnelFailure>,
    /// Depth of the tip below the rim (m, positive inside).
    pub tip_depth_m: f64,
    /// Radial distance of the tip centre from the port axis (m).
    pub tip_radial_m: f64,
    /// Engine translation since the start (m).
    pub engine_shift_m: f64,
    /// Engine rotation since the start (rad).
    pub engine_rotation_rad: f64,
    /// How far the funnel moved relative to the tcp since the grasp (m).
    pub slip_in_hand_m: f64,
}

/// Scores an insertion. `t_funnel_tip`: tip frame in the funnel frame; `t_engine_port`: port in the engine
/// frame; `port_radius_m` and `tip_radius_m` from the object models; `t_tcp_funnel_grasped`: the funnel's
/// pose in the tcp frame right after the grasp.
#[allow(clippy::too_many_arguments)]
pub fn score_funnel_insertion<W: ScoredWorld + ?Sized>(
    world: &W,
    monitor: &TrialMonitor,
    t_funnel_tip: &Isometry3<f64>,
    t_engine_port: &Isometry3<f64>,
    port_radius_m: f64,
    tip_radius_m: f64,
    tcp_link: &str,
    t_tcp_funnel_grasped: &Isometry3<f64>,
) -> Result<FunnelScore, PhysicsError> {
    let t_world_funnel = world.object_pose(&monitor.object)?;
    let t_world_port = world.object_pose(&monitor.engine)? * t_engine_port;
    let tip = t_world_port.inverse() * t_world_funnel * t_funnel_tip;
    let depth = -tip.translation.z;
    let radial = tip.translation.vector.xy().norm();
    let (shift, rot) = monitor.engine_motion(world)?;
    let t_tcp_funnel = world.link_pose(tcp_link)?.inverse() * t_world_funnel;
    let slip = (t_tcp_funnel.translation.vector - t_tcp_funnel_grasped.translation.vector).norm();
    // The whole tip circle must be inside the bore: its centre within port − tip radius.
    let inside = depth >= INSERTION_TRAVEL_M && radial + tip_radius_m <= port_radius_m;
    let engine_ok = shift < ENGINE_MAX_SHIFT_M && rot < ENGINE_MAX_ROTATION_RAD;
    let success = inside && engine_ok;
    let failure = if success {
        None
    } else if !engine_ok {
        Some(FunnelFailure::EnginePushed)
    } else if monitor.max_tip_depth_m < TIP_ENTRY_M && monitor.peak_object_engine_n > RIM_FORCE_N {
        Some(FunnelFailure::RimCollision)
    } else if slip > FUNNEL_SLIP_M {
        Some(FunnelFailure::SlippedInHand)
    } else {
        Some(FunnelFailure::Missed)
    };
    let _ = monitor.engine_owner();
    Ok(FunnelScore {
        success,
        failure,
        tip_depth_m: depth,
        tip_radial_m: radial,
        engine_shift_m: shift,
        engine_rotation_rad: rot,
        slip_in_hand_m: slip,
    })
}
