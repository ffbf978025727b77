//! Building a [`WorldSpec`] from the project's robot model and scene objects.

use std::collections::HashMap;

use nalgebra::Isometry3;
use robots::models::{names, SystemModel};
use scenes::objects::ObjectKind;

use super::decompose::pieces_for;
use super::error::PhysicsError;
use super::objects::ObjectSpec;
use super::robot::RobotSpec;
use super::world::{OwnerKind, PhysicsWorld, WorldSpec};

/// URDF links of the 2F-85 that are finger pads.
pub const PAD_LINKS: [&str; 2] = [names::LEFT_PAD, names::RIGHT_PAD];

/// The system robot (torso, head, iiwa14, 2F-85) with the head held at `head` = [pan, tilt] (rad): the head
/// is welded, the arm's seven joints and the gripper move.
pub fn system_robot(system: &SystemModel, head: [f64; 2]) -> Result<RobotSpec, PhysicsError> {
    let frozen: HashMap<String, f64> =
        [(names::JOINT_HEAD_PAN.to_string(), head[0]), (names::JOINT_HEAD_TILT.to_string(), head[1])]
            .into_iter()
            .collect();
    RobotSpec::from_tree(&system.tree, &frozen)
}

/// An object of a known kind with its default physical properties.
pub fn object_of_kind(name: &str, kind: &ObjectKind, t_world_object: Isometry3<f64>) -> ObjectSpec {
    let props = kind.default_physics();
    ObjectSpec {
        name: name.to_string(),
        class: kind.class(),
        t_world_object,
        mass_kg: props.mass_kg,
        friction: props.friction,
        restitution: props.restitution,
        is_static: matches!(kind, ObjectKind::Table),
        pieces: pieces_for(kind),
    }
}

/// A world spec with the system robot at `t_world_robot`, arm at `arm_q` (J1..J7, rad), gripper open, and the
/// given objects.
pub fn system_world(
    system: &SystemModel,
    t_world_robot: Isometry3<f64>,
    head: [f64; 2],
    arm_q: &[f64; 7],
    objects: Vec<ObjectSpec>,
) -> Result<WorldSpec, PhysicsError> {
    let robot = system_robot(system, head)?;
    let mut initial_positions: Vec<(String, f64)> =
        names::JOINTS_ARM.iter().zip(arm_q).map(|(n, q)| (n.to_string(), *q)).collect();
    initial_positions.push((names::JOINT_GRIPPER.to_string(), 0.0425));
    Ok(WorldSpec {
        robot,
        t_world_robot,
        initial_positions,
        pad_links: PAD_LINKS.iter().map(|s| s.to_string()).collect(),
        objects,
        floor: true,
    })
}

/// The physics world of a scene instance: the system robot at the instance's placement (head welded at its
/// pan/tilt, arm at its `arm_q` or `default_arm_q`, gripper open), every placed object with the scene's mass,
/// friction and restitution and the convex pieces of its kind.
pub fn world_from_scene(
    system: &SystemModel,
    instance: &scenes::SceneInstance,
    default_arm_q: &[f64; 7],
) -> Result<WorldSpec, PhysicsError> {
    let placement = &instance.robot;
    let arm_q = placement.arm_q.unwrap_or(*default_arm_q);
    let objects = instance
        .objects
        .iter()
        .map(|o| ObjectSpec {
            name: o.name.clone(),
            class: o.class,
            t_world_object: o.t_world_object,
            mass_kg: o.mass_kg,
            friction: o.friction,
            restitution: o.restitution,
            is_static: o.is_static,
            pieces: pieces_for(&o.kind),
        })
        .collect();
    system_world(system, placement.t_world_base, [placement.head_pan, placement.head_tilt], &arm_q, objects)
}

/// Opens the gripper of `spec` so that each pad stands `gap_m` clear of a held object whose faces under the
/// pads are `half_width_m` from the TCP's centre plane (m): `finger_joint` is each pad's distance from that
/// plane (robots' 2F-85 URDF), so its start value is `half_width_m + gap_m`. The pads then close on the
/// object at the finger speed and grip force of the physics parameters once a plan commands
/// [`GripperAction::Close`](super::GripperAction::Close).
pub fn open_pads_around(spec: &mut WorldSpec, half_width_m: f64, gap_m: f64) -> Result<(), PhysicsError> {
    let max = robots::models::GRIPPER_MAX_OPENING_M / 2.0;
    let travel = half_width_m + gap_m;
    if !(half_width_m > 0.0 && gap_m >= 0.0 && travel <= max) {
        return Err(PhysicsError::Plan {
            message: format!(
                "an object {:.1} mm wide with {:.2} mm gaps does not fit the open 2F-85 ({:.0} mm)",
                2e3 * half_width_m,
                1e3 * gap_m,
                2e3 * max
            ),
        });
    }
    let joint = spec
        .initial_positions
        .iter_mut()
        .find(|(n, _)| n == names::JOINT_GRIPPER)
        .ok_or_else(|| PhysicsError::Unknown { kind: "joint", name: names::JOINT_GRIPPER.to_string() })?;
    joint.1 = travel;
    Ok(())
}

/// How far an object placed in the hand starts from the robot (m, negative: overlapping), before any step.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HandClearance {
    /// Smallest distance to a finger pad.
    pub pad_m: f64,
    /// Smallest distance to any other robot link (palm, fingers, wrist, arm); [`HAND_CLEARANCE_RANGE_M`]
    /// when none is nearer than that.
    pub other_m: f64,
    /// The link at [`Self::other_m`] (empty when none is in range).
    pub other_link: String,
}

/// Distance up to which [`hand_clearance`] measures (m).
pub const HAND_CLEARANCE_RANGE_M: f64 = 0.05;

/// The clearance between `object` and the robot's links in `world` as built (call it before the first step).
pub fn hand_clearance(world: &PhysicsWorld, object: &str) -> Result<HandClearance, PhysicsError> {
    let obj = world
        .owner_index(object)
        .ok_or_else(|| PhysicsError::Unknown { kind: "object", name: object.to_string() })?;
    let mut c = HandClearance {
        pad_m: HAND_CLEARANCE_RANGE_M,
        other_m: HAND_CLEARANCE_RANGE_M,
        other_link: String::new(),
    };
    for (i, owner) in world.owners().iter().enumerate() {
        let OwnerKind::Robot { pad, .. } = owner.kind else { continue };
        let Some(d) = world.owner_distance(obj, i, HAND_CLEARANCE_RANGE_M) else { continue };
        if pad {
            c.pad_m = c.pad_m.min(d);
        } else if d < c.other_m {
            c.other_m = d;
            c.other_link = owner.name.clone();
        }
    }
    Ok(c)
}
