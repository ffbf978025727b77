//! Building a [`WorldSpec`] from the project's robot model and scene objects.

use std::collections::HashMap;

use nalgebra::Isometry3;
use robots::models::{names, SystemModel};
use scenes::objects::ObjectKind;

use super::decompose::pieces_for;
use super::error::PhysicsError;
use super::objects::ObjectSpec;
use super::robot::RobotSpec;
use super::world::WorldSpec;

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
