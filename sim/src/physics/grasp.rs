//! Closing the gripper on an object placed between the open pads, with a record of what the first steps did:
//! an object that starts inside the gripper's body is thrown out by contact impulses of hundreds of newtons
//! and pushes the fingers open; one placed clear of it is only squeezed by the pads.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::world::{OwnerKind, PhysicsWorld};
use super::PhysicsError;

/// What happened while the gripper closed on an object and held it (world frame, SI units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraspSettle {
    /// Largest total force between the object and the pads in one step (N): the squeeze, at most about the
    /// grip force per pad plus what holds the object's weight.
    pub peak_pad_force_n: f64,
    /// Largest total force in one step between the object and anything but the pads, or between the robot
    /// and anything but the object (N): contact with the palm, the finger links, the arm or the scene.
    pub peak_other_force_n: f64,
    /// Deepest penetration of any contact point of the object or the robot (m, positive inside).
    pub max_penetration_m: f64,
    /// Simulated time of the step with the largest force of either kind (s from the start of the settle).
    pub peak_at_s: f64,
    /// Opening between the pads at the start and the end (m).
    pub opening_start_m: f64,
    /// Opening at the end (m).
    pub opening_end_m: f64,
    /// Widest opening seen (m): above the start, the object pushed the fingers apart.
    pub opening_max_m: f64,
    /// How far the object's origin moved down (against gravity's direction, world z) from the start to the
    /// end (m, positive down).
    pub drop_m: f64,
    /// How far the object's origin moved in the frame of `tcp_link` from the start to the end (m).
    pub shift_in_hand_m: f64,
}

/// Steps `world` until its loaded plan is over (the caller's plan closes the gripper on `object` and holds
/// the arm) and records contact forces, penetration, the pad opening and the object's motion every step;
/// `tcp_link` is the hand frame the in-hand shift is measured in.
pub fn run_grasp_settle(
    world: &mut PhysicsWorld,
    object: &str,
    tcp_link: &str,
) -> Result<GraspSettle, PhysicsError> {
    let unknown = || PhysicsError::Unknown { kind: "object", name: object.to_string() };
    let obj = world.owner_index(object).ok_or_else(unknown)?;
    let t0 = world.time_s();
    let p0 = world.object_pose(object)?.translation.vector;
    let t_tcp_obj0 = world.link_pose(tcp_link)?.inverse() * world.object_pose(object)?;
    let opening_start_m = world.gripper_opening_m().unwrap_or(f64::NAN);
    let mut s = GraspSettle {
        peak_pad_force_n: 0.0,
        peak_other_force_n: 0.0,
        max_penetration_m: 0.0,
        peak_at_s: 0.0,
        opening_start_m,
        opening_end_m: opening_start_m,
        opening_max_m: opening_start_m,
        drop_m: 0.0,
        shift_in_hand_m: 0.0,
    };
    let end = world.plan_end_s();
    while world.time_s() + 0.5 * world.params().dt < end {
        world.step();
        let (mut pad, mut other) = (0.0, 0.0);
        let mut pairs = Vec::new();
        for c in world.contacts_now() {
            let kind = |i: usize| world.owners()[i].kind.clone();
            let robot = |k: &OwnerKind| matches!(k, OwnerKind::Robot { .. });
            let is_pad = |k: &OwnerKind| matches!(k, OwnerKind::Robot { pad: true, .. });
            let (ka, kb) = (kind(c.a), kind(c.b));
            let with_obj = c.a == obj || c.b == obj;
            if with_obj && (is_pad(&ka) || is_pad(&kb)) {
                pad += c.force_n;
            } else if with_obj || robot(&ka) || robot(&kb) {
                other += c.force_n;
            } else {
                continue;
            }
            pairs.push((c.a, c.b));
        }
        for (a, b) in pairs {
            for (_, _, _, dist) in world.contact_points(a, b) {
                s.max_penetration_m = s.max_penetration_m.max(-dist);
            }
        }
        if pad > s.peak_pad_force_n || other > s.peak_other_force_n {
            s.peak_at_s = world.time_s() - t0;
        }
        s.peak_pad_force_n = s.peak_pad_force_n.max(pad);
        s.peak_other_force_n = s.peak_other_force_n.max(other);
        if let Some(o) = world.gripper_opening_m() {
            s.opening_max_m = s.opening_max_m.max(o);
            s.opening_end_m = o;
        }
    }
    let p1 = world.object_pose(object)?.translation.vector;
    s.drop_m = (p0 - p1).dot(&Vector3::z());
    let t_tcp_obj1 = world.link_pose(tcp_link)?.inverse() * world.object_pose(object)?;
    s.shift_in_hand_m = (t_tcp_obj1.translation.vector - t_tcp_obj0.translation.vector).norm();
    Ok(s)
}
