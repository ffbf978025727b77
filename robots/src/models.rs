//! The robot models of this project, embedded at compile time, and the assembled system.
//!
//! System joint order (`q` of [`SystemModel::tree`]): `head_pan`, `head_tilt`, `iiwa_joint_1` ..
//! `iiwa_joint_7`, `finger_joint` (10 entries; `right_finger_joint` mimics `finger_joint`).

use std::ops::Range;

use nalgebra::{Isometry3, Translation3};

use crate::kinematics::{KinematicTree, LinkId};

/// iiwa14 URDF text.
pub const IIWA14_URDF: &str = include_str!("../urdf/iiwa14.urdf");
/// Robotiq 2F-85 URDF text.
pub const GRIPPER_2F85_URDF: &str = include_str!("../urdf/robotiq_2f85.urdf");
/// Torso + PTU-E46 head + Kinect1 URDF text.
pub const TORSO_HEAD_URDF: &str = include_str!("../urdf/torso_head.urdf");

/// Link and joint names shared by the models.
pub mod names {
    /// Torso base on the floor (the system's root frame).
    pub const TORSO_BASE: &str = "torso_base";
    /// Torso column.
    pub const TORSO_COLUMN: &str = "torso_column";
    /// Frame on the torso where the iiwa base is mounted.
    pub const ARM_MOUNT: &str = "arm_mount";
    /// iiwa base link.
    pub const ARM_BASE: &str = "iiwa_link_0";
    /// iiwa last link (after joint 7).
    pub const ARM_LINK_7: &str = "iiwa_link_7";
    /// iiwa tool flange (mounting face; z out of the flange).
    pub const FLANGE: &str = "iiwa_flange";
    /// Gripper base (its mounting face, on the flange).
    pub const GRIPPER_BASE: &str = "gripper_base";
    /// Left finger (moves along +y of the gripper base as the gripper opens).
    pub const LEFT_FINGER: &str = "left_finger";
    /// Right finger (mimic of the left).
    pub const RIGHT_FINGER: &str = "right_finger";
    /// Left pad (22 x 8 x 19 mm box, inner face towards the centre plane).
    pub const LEFT_PAD: &str = "left_pad";
    /// Right pad.
    pub const RIGHT_PAD: &str = "right_pad";
    /// Tool centre point between the pad centres; z is the approach direction.
    pub const TCP: &str = "tcp";
    /// Pan stage of the PTU.
    pub const HEAD_PAN: &str = "head_pan_link";
    /// Tilt stage of the PTU (carries the Kinect).
    pub const HEAD_TILT: &str = "head_tilt_link";
    /// Kinect1 body (REP-103 axes, box centre).
    pub const KINECT: &str = "kinect1";
    /// Kinect1 IR (depth) camera optical frame.
    pub const KINECT_IR: &str = "kinect_ir_optical";
    /// Kinect1 RGB camera optical frame.
    pub const KINECT_RGB: &str = "kinect_rgb_optical";
    /// Kinect1 IR projector frame (optical axes).
    pub const KINECT_PROJECTOR: &str = "kinect_projector";

    /// Pan joint (about +z).
    pub const JOINT_HEAD_PAN: &str = "head_pan";
    /// Tilt joint (about -y: negative looks down).
    pub const JOINT_HEAD_TILT: &str = "head_tilt";
    /// iiwa joint names, J1..J7.
    pub const JOINTS_ARM: [&str; 7] = [
        "iiwa_joint_1",
        "iiwa_joint_2",
        "iiwa_joint_3",
        "iiwa_joint_4",
        "iiwa_joint_5",
        "iiwa_joint_6",
        "iiwa_joint_7",
    ];
    /// Gripper joint: each finger's distance from the centre plane (m), 0 = closed.
    pub const JOINT_GRIPPER: &str = "finger_joint";
}

fn embedded(xml: &str, name: &str) -> KinematicTree {
    // The embedded files are tested; a failure here is a build defect, not user input.
    KinematicTree::from_urdf_str(xml, name).unwrap_or_else(|e| panic!("embedded URDF is broken: {e}"))
}

/// The KUKA LBR iiwa14 (7 joints), rooted at `iiwa_link_0`.
pub fn iiwa14() -> KinematicTree {
    embedded(IIWA14_URDF, "embedded:robots/urdf/iiwa14.urdf")
}

/// The Robotiq 2F-85 (1 actuated joint, `finger_joint`), rooted at `gripper_base`.
pub fn gripper_2f85() -> KinematicTree {
    embedded(GRIPPER_2F85_URDF, "embedded:robots/urdf/robotiq_2f85.urdf")
}

/// Torso with the PTU-E46 head and the Kinect1 frames (2 joints: `head_pan`, `head_tilt`), rooted at
/// `torso_base`.
pub fn torso_head() -> KinematicTree {
    embedded(TORSO_HEAD_URDF, "embedded:robots/urdf/torso_head.urdf")
}

/// Maximum opening between the 2F-85 pads (m).
pub const GRIPPER_MAX_OPENING_M: f64 = 0.085;

/// `T_flange_gripperbase`: the gripper's mounting face sits on the flange, axes aligned.
pub fn t_flange_gripper() -> Isometry3<f64> {
    Isometry3::identity()
}

/// `T_flange_tcp`: the tool centre point (between the pads, z along the approach) in the flange frame.
pub fn t_flange_tcp() -> Isometry3<f64> {
    t_flange_gripper() * Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.125), Default::default())
}

/// The whole robot: torso + head, the iiwa14 on `arm_mount`, the 2F-85 on the flange. Root: `torso_base`.
///
/// The attaching fixed joints are named `arm_mount_to_iiwa_link_0` and `iiwa_flange_to_gripper_base`.
#[derive(Clone, Debug)]
pub struct SystemModel {
    /// The assembled tree; `q` order is documented in this module.
    pub tree: KinematicTree,
    /// Frequently used links of `tree`, looked up once.
    pub links: SystemLinks,
}

/// Link ids of the frames most code needs, in [`SystemModel::tree`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SystemLinks {
    /// `torso_base` (the root).
    pub torso_base: LinkId,
    /// `iiwa_link_0`.
    pub arm_base: LinkId,
    /// `iiwa_flange`.
    pub flange: LinkId,
    /// `tcp`.
    pub tcp: LinkId,
    /// `left_pad`.
    pub left_pad: LinkId,
    /// `right_pad`.
    pub right_pad: LinkId,
    /// `head_tilt_link`.
    pub head_tilt: LinkId,
    /// `kinect_ir_optical`.
    pub kinect_ir: LinkId,
    /// `kinect_rgb_optical`.
    pub kinect_rgb: LinkId,
    /// `kinect_projector`.
    pub kinect_projector: LinkId,
}

impl SystemModel {
    /// Number of entries of `q` (10).
    pub const NUM_POSITIONS: usize = 10;

    /// Indices of the iiwa joints J1..J7 in `q`.
    pub fn arm_joint_range() -> Range<usize> {
        2..9
    }

    /// Indices of `head_pan` and `head_tilt` in `q`.
    pub fn head_joint_indices() -> [usize; 2] {
        [0, 1]
    }

    /// Index of the gripper joint (`finger_joint`, each finger's travel, 0..0.0425 m) in `q`.
    pub fn gripper_joint_index() -> usize {
        9
    }

    /// Builds a system configuration from head `[pan, tilt]` (rad), arm J1..J7 (rad) and the opening between
    /// the pads (m, 0..0.085; each finger moves half of it).
    pub fn compose_q(head: [f64; 2], arm: &[f64; 7], gripper_opening_m: f64) -> Vec<f64> {
        let mut q = Vec::with_capacity(Self::NUM_POSITIONS);
        q.extend_from_slice(&head);
        q.extend_from_slice(arm);
        q.push(0.5 * gripper_opening_m);
        q
    }

    /// The arm part of a system configuration.
    ///
    /// # Panics
    /// If `q` has fewer than 9 entries.
    pub fn arm_q(q: &[f64]) -> [f64; 7] {
        let mut a = [0.0; 7];
        a.copy_from_slice(&q[Self::arm_joint_range()]);
        a
    }

    /// Opening between the pads (m) of a system configuration.
    ///
    /// # Panics
    /// If `q` has fewer than 10 entries.
    pub fn gripper_opening_m(q: &[f64]) -> f64 {
        2.0 * q[Self::gripper_joint_index()]
    }
}

/// The assembled system (see [`SystemModel`]).
pub fn system() -> SystemModel {
    let mut tree = torso_head();
    tree.attach(names::ARM_MOUNT, iiwa14(), Isometry3::identity()).expect("iiwa attaches to the torso");
    tree.attach(names::FLANGE, gripper_2f85(), t_flange_gripper()).expect("gripper attaches to the flange");
    debug_assert_eq!(tree.num_positions(), SystemModel::NUM_POSITIONS);
    let id = |name: &str| tree.link_id(name).unwrap_or_else(|| panic!("system model lacks link {name}"));
    let links = SystemLinks {
        torso_base: id(names::TORSO_BASE),
        arm_base: id(names::ARM_BASE),
        flange: id(names::FLANGE),
        tcp: id(names::TCP),
        left_pad: id(names::LEFT_PAD),
        right_pad: id(names::RIGHT_PAD),
        head_tilt: id(names::HEAD_TILT),
        kinect_ir: id(names::KINECT_IR),
        kinect_rgb: id(names::KINECT_RGB),
        kinect_projector: id(names::KINECT_PROJECTOR),
    };
    SystemModel { tree, links }
}
