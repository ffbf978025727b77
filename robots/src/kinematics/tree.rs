//! The kinematic tree data model, name look-ups, joint limits and tree assembly.

use std::collections::HashMap;

use nalgebra::{Isometry3, Matrix3, Unit, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::RobotError;

/// Index of a link in [`KinematicTree::links`] (and in the output of [`KinematicTree::link_poses`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct LinkId(pub usize);

/// How a joint moves its child relative to its parent.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum JointKind {
    /// Rigid connection, no degree of freedom.
    Fixed,
    /// Rotation about the joint axis (URDF `revolute` and `continuous`), radians.
    Revolute,
    /// Translation along the joint axis, metres.
    Prismatic,
}

/// Joint limits: position `lower..=upper` (rad or m), `velocity` (rad/s or m/s), `effort` (N·m or N).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    /// Lowest position (rad or m); `-inf` for continuous joints.
    pub lower: f64,
    /// Highest position (rad or m); `+inf` for continuous joints.
    pub upper: f64,
    /// Speed limit (rad/s or m/s).
    pub velocity: f64,
    /// Torque or force limit (N·m or N).
    pub effort: f64,
}

impl JointLimits {
    /// True when `lower <= value <= upper`.
    pub fn contains(&self, value: f64) -> bool {
        value >= self.lower && value <= self.upper
    }
}

/// A geometric primitive in its own frame (metres).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// Axis-aligned box centred at the origin with full edge lengths `size`.
    Box {
        /// Edge lengths along x, y, z (m).
        size: Vector3<f64>,
    },
    /// Cylinder along z, centred at the origin.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Full length along z (m).
        length: f64,
    },
    /// Sphere centred at the origin.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// Capsule: a cylinder of `length` along z, centred, capped by hemispheres (total extent `length + 2 radius`).
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Length of the cylindrical part along z (m).
        length: f64,
    },
    /// A mesh file, as named in the URDF, with a per-axis scale.
    Mesh {
        /// File name as written in the URDF.
        filename: String,
        /// Scale per axis.
        scale: Vector3<f64>,
    },
}

/// One visual or collision element of a link.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkGeometry {
    /// Pose of the geometry frame in the link frame.
    pub t_link_geometry: Isometry3<f64>,
    /// The primitive.
    pub shape: Shape,
    /// Colour (linear RGBA in 0..1) when the URDF gives one (directly or by a named material).
    pub rgba: Option<[f64; 4]>,
}

/// Mass properties of a link.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Inertial {
    /// Mass (kg).
    pub mass: f64,
    /// Pose of the centre-of-mass frame in the link frame.
    pub t_link_com: Isometry3<f64>,
    /// Rotational inertia about the centre of mass, in the COM frame (kg·m²).
    pub inertia: Matrix3<f64>,
}

/// A rigid body of the tree.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Link {
    /// Unique name.
    pub name: String,
    /// Visual geometry (what a camera sees).
    pub visuals: Vec<LinkGeometry>,
    /// Collision geometry (what planning and physics test).
    pub collisions: Vec<LinkGeometry>,
    /// Mass properties, if the URDF gives them.
    pub inertial: Option<Inertial>,
    /// Index into [`KinematicTree::joints`] of the joint whose child this is; `None` for the root.
    pub parent_joint: Option<usize>,
}

/// A `<mimic>` relation resolved to an actuated leader: `value = multiplier * q[leader] + offset`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mimic {
    /// Index into `q` of the actuated joint this one follows.
    pub leader_q: usize,
    /// Multiplier.
    pub multiplier: f64,
    /// Offset (rad or m).
    pub offset: f64,
}

/// A joint connecting a parent link to a child link.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    /// Unique name.
    pub name: String,
    /// Kind of motion.
    pub kind: JointKind,
    /// Parent link.
    pub parent: LinkId,
    /// Child link.
    pub child: LinkId,
    /// Pose of the joint frame (at zero position) in the parent link frame; the child frame is the joint
    /// frame moved by the joint's motion.
    pub t_parent_joint: Isometry3<f64>,
    /// Unit axis of motion in the joint frame (unused for fixed joints).
    pub axis: Unit<Vector3<f64>>,
    /// Limits (for fixed joints all zero).
    pub limits: JointLimits,
    /// Index into `q` for actuated (non-mimic, non-fixed) joints.
    pub q_index: Option<usize>,
    /// For mimic joints: the leader and the affine relation.
    pub mimic: Option<Mimic>,
}

impl Joint {
    /// Position of this joint (rad or m) for configuration `q`; zero for fixed joints.
    #[inline]
    pub fn position(&self, q: &[f64]) -> f64 {
        match (self.q_index, &self.mimic) {
            (Some(i), _) => q[i],
            (None, Some(m)) => m.multiplier * q[m.leader_q] + m.offset,
            (None, None) => 0.0,
        }
    }

    /// Pose of the child link frame in the parent link frame at joint position `value`.
    #[inline]
    pub fn t_parent_child(&self, value: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Fixed => self.t_parent_joint,
            JointKind::Revolute => {
                self.t_parent_joint * nalgebra::UnitQuaternion::from_axis_angle(&self.axis, value)
            }
            JointKind::Prismatic => {
                self.t_parent_joint * nalgebra::Translation3::from(self.axis.into_inner() * value)
            }
        }
    }
}

/// A tree of links connected by joints, rooted at [`KinematicTree::root_link`].
///
/// Links are stored so that every parent precedes its children (the root is `LinkId(0)`), which lets forward
/// kinematics run in one pass. The configuration vector `q` holds one entry per actuated joint (revolute or
/// prismatic, not mimic), in the order of [`KinematicTree::joint_names`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KinematicTree {
    pub(crate) name: String,
    pub(crate) links: Vec<Link>,
    pub(crate) joints: Vec<Joint>,
    /// Joint index for every entry of q.
    pub(crate) actuated: Vec<usize>,
    pub(crate) link_index: HashMap<String, usize>,
}

impl KinematicTree {
    /// Builds a tree from validated parts: links ordered parents-first with the root at index 0, joints
    /// referencing valid links, `q_index` numbering the actuated joints 0..n. Used by the URDF loader and
    /// by [`KinematicTree::attach`].
    pub(crate) fn from_parts(name: String, links: Vec<Link>, joints: Vec<Joint>) -> Self {
        let mut actuated: Vec<(usize, usize)> =
            joints.iter().enumerate().filter_map(|(j, joint)| joint.q_index.map(|i| (i, j))).collect();
        actuated.sort();
        let actuated = actuated.into_iter().map(|(_, j)| j).collect();
        let link_index = links.iter().enumerate().map(|(i, l)| (l.name.clone(), i)).collect();
        Self { name, links, joints, actuated, link_index }
    }

    /// The robot name (URDF `<robot name>`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The root link (no parent joint); always `LinkId(0)`.
    pub fn root_link(&self) -> LinkId {
        LinkId(0)
    }

    /// All links, indexed by [`LinkId`]; parents precede children.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// One link.
    ///
    /// # Panics
    /// If `id` is not a link of this tree.
    pub fn link(&self, id: LinkId) -> &Link {
        &self.links[id.0]
    }

    /// All joints (fixed ones included), in tree order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The parent link of `id`, `None` for the root.
    pub fn parent(&self, id: LinkId) -> Option<LinkId> {
        self.links[id.0].parent_joint.map(|j| self.joints[j].parent)
    }

    /// Looks a link up by name.
    pub fn link_id(&self, name: &str) -> Option<LinkId> {
        self.link_index.get(name).map(|&i| LinkId(i))
    }

    /// Looks a link up by name, with an error naming the model and the link when it is missing.
    pub fn link_id_or_err(&self, name: &str) -> Result<LinkId, RobotError> {
        self.link_id(name)
            .ok_or_else(|| RobotError::UnknownLink { model: self.name.clone(), link: name.to_string() })
    }

    /// Index of a joint in [`KinematicTree::joints`] by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Index into `q` of an actuated joint by name (`None` for fixed, mimic or unknown joints).
    pub fn q_index(&self, joint_name: &str) -> Option<usize> {
        self.joints.iter().find(|j| j.name == joint_name).and_then(|j| j.q_index)
    }

    /// Number of entries of `q`: actuated (revolute or prismatic, non-mimic) joints.
    pub fn num_positions(&self) -> usize {
        self.actuated.len()
    }

    /// Names of the actuated joints, in `q` order.
    pub fn joint_names(&self) -> Vec<&str> {
        self.actuated.iter().map(|&j| self.joints[j].name.as_str()).collect()
    }

    /// Limits of the actuated joints, in `q` order.
    pub fn joint_limits(&self) -> Vec<JointLimits> {
        self.actuated.iter().map(|&j| self.joints[j].limits).collect()
    }

    /// The all-zero configuration.
    pub fn zero_q(&self) -> Vec<f64> {
        vec![0.0; self.num_positions()]
    }

    /// Configuration in the middle of every joint's range (zero for unbounded joints).
    pub fn mid_q(&self) -> Vec<f64> {
        self.joint_limits()
            .iter()
            .map(|l| if l.lower.is_finite() && l.upper.is_finite() { 0.5 * (l.lower + l.upper) } else { 0.0 })
            .collect()
    }

    /// Checks every actuated joint against its position limits (and rejects NaN).
    ///
    /// # Errors
    /// [`RobotError::LimitViolation`] for the first joint outside its range.
    ///
    /// # Panics
    /// If `q.len() != self.num_positions()`.
    pub fn check_limits(&self, q: &[f64]) -> Result<(), RobotError> {
        self.assert_q_len(q);
        for (&j, &value) in self.actuated.iter().zip(q) {
            let joint = &self.joints[j];
            if !joint.limits.contains(value) {
                return Err(RobotError::LimitViolation {
                    joint: joint.name.clone(),
                    value,
                    lower: joint.limits.lower,
                    upper: joint.limits.upper,
                });
            }
        }
        Ok(())
    }

    /// Clamps every entry of `q` into its joint's position range.
    ///
    /// # Panics
    /// If `q.len() != self.num_positions()`.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        self.assert_q_len(q);
        for (&j, value) in self.actuated.iter().zip(q.iter_mut()) {
            let l = &self.joints[j].limits;
            *value = value.clamp(l.lower, l.upper);
        }
    }

    #[inline]
    pub(crate) fn assert_q_len(&self, q: &[f64]) {
        assert_eq!(
            q.len(),
            self.num_positions(),
            "robot '{}': configuration has {} entries but the tree has {} actuated joints",
            self.name,
            q.len(),
            self.num_positions()
        );
    }

    /// Attaches `child` under the link `parent_link` through a new fixed joint named
    /// `"{parent_link}_to_{child root}"`, placing the child's root at `t_parent_child` (pose of the child root
    /// in the parent link frame). The child's actuated joints are appended to `q` after this tree's.
    ///
    /// # Errors
    /// [`RobotError::UnknownLink`] if `parent_link` does not exist; [`RobotError::NameClash`] if a link or
    /// joint name (including the new joint's) exists in both trees.
    pub fn attach(
        &mut self,
        parent_link: &str,
        child: KinematicTree,
        t_parent_child: Isometry3<f64>,
    ) -> Result<(), RobotError> {
        let parent = self.link_id_or_err(parent_link)?;
        let clash = |name: &str| RobotError::NameClash {
            model: self.name.clone(),
            child_model: child.name.clone(),
            name: name.to_string(),
        };
        let joint_names: std::collections::HashSet<&str> =
            self.joints.iter().map(|j| j.name.as_str()).collect();
        for l in &child.links {
            if self.link_index.contains_key(&l.name) {
                return Err(clash(&l.name));
            }
        }
        for j in &child.joints {
            if joint_names.contains(j.name.as_str()) {
                return Err(clash(&j.name));
            }
        }
        let new_joint_name = format!("{}_to_{}", parent_link, child.links[0].name);
        if joint_names.contains(new_joint_name.as_str())
            || child.joints.iter().any(|j| j.name == new_joint_name)
        {
            return Err(clash(&new_joint_name));
        }

        let link_offset = self.links.len();
        let joint_offset = self.joints.len();
        let q_offset = self.num_positions();
        let mut links = child.links;
        let mut joints = child.joints;
        for l in &mut links {
            l.parent_joint = Some(l.parent_joint.map_or(joint_offset + joints.len(), |j| j + joint_offset));
        }
        for j in &mut joints {
            j.parent = LinkId(j.parent.0 + link_offset);
            j.child = LinkId(j.child.0 + link_offset);
            j.q_index = j.q_index.map(|i| i + q_offset);
            if let Some(m) = &mut j.mimic {
                m.leader_q += q_offset;
            }
        }
        joints.push(Joint {
            name: new_joint_name,
            kind: JointKind::Fixed,
            parent,
            child: LinkId(link_offset),
            t_parent_joint: t_parent_child,
            axis: Vector3::z_axis(),
            limits: JointLimits { lower: 0.0, upper: 0.0, velocity: 0.0, effort: 0.0 },
            q_index: None,
            mimic: None,
        });
        self.links.extend(links);
        self.joints.extend(joints);
        *self = Self::from_parts(
            std::mem::take(&mut self.name),
            std::mem::take(&mut self.links),
            std::mem::take(&mut self.joints),
        );
        Ok(())
    }
}
