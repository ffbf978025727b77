//! The robot as the physics world sees it: rigid bodies (URDF links merged across fixed joints) connected by
//! revolute and prismatic joints, built from a [`robots::KinematicTree`].

use std::collections::HashMap;

use nalgebra::{Isometry3, Matrix3, Unit, Vector3};
use robots::kinematics::{JointKind, KinematicTree, Shape};
use serde::{Deserialize, Serialize};

use super::error::PhysicsError;
use super::shapes::{ConvexGeometry, ConvexPiece};

/// Kind of a moving joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MovingJointKind {
    /// Rotation about the axis (rad).
    Revolute,
    /// Translation along the axis (m).
    Prismatic,
}

/// `value = multiplier * leader + offset`, for joints that follow another (the second 2F-85 finger).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MimicSpec {
    /// Name of the leading joint.
    pub leader: String,
    /// Multiplier.
    pub multiplier: f64,
    /// Offset (rad or m).
    pub offset: f64,
}

/// A moving joint between a body and its parent body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotJoint {
    /// Joint name (URDF).
    pub name: String,
    /// Revolute or prismatic.
    pub kind: MovingJointKind,
    /// Pose of the joint frame at zero position in the parent BODY frame (fixed joints above already folded in).
    pub t_parent_joint: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Lower position limit (rad or m).
    pub lower: f64,
    /// Upper position limit (rad or m).
    pub upper: f64,
    /// Speed limit (rad/s or m/s).
    pub velocity: f64,
    /// Torque or force limit (N·m or N).
    pub effort: f64,
    /// Set for joints that follow another one.
    pub mimic: Option<MimicSpec>,
}

/// What a robot body is for; decides control and contact bookkeeping.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BodyRole {
    /// The fixed root (torso, arm base, head).
    Base,
    /// An arm link (moved by a revolute joint).
    Arm,
    /// A gripper finger (moved by a prismatic joint); its collision pieces are the pads.
    Finger,
}

/// One rigid body of the robot: one URDF link plus every link fixed to it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotBody {
    /// Name of the URDF link that owns the body (the one below the moving joint).
    pub name: String,
    /// All URDF links merged into this body, with their pose in the body frame (`T_body_link`).
    pub links: Vec<(String, Isometry3<f64>)>,
    /// Index of the parent body; `None` for the root.
    pub parent: Option<usize>,
    /// The joint to the parent; `None` for the root.
    pub joint: Option<RobotJoint>,
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, in body-frame axes (kg·m²).
    pub inertia: Matrix3<f64>,
    /// Collision pieces in the body frame, each with the URDF link it came from.
    pub collisions: Vec<(String, ConvexPiece)>,
    /// What the body is for.
    pub role: BodyRole,
}

/// A robot ready to become a rapier multibody. Bodies are ordered parents first; body 0 is the root.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotSpec {
    /// Model name.
    pub name: String,
    /// The bodies.
    pub bodies: Vec<RobotBody>,
}

/// Smallest mass and inertia given to bodies without (or with negligible) URDF inertials, so the multibody
/// mass matrix stays well conditioned.
const MIN_MASS: f64 = 0.01;

/// Mass (kg), centre of mass (m) and inertia about that centre (kg·m²), all in one body's frame and axes.
pub(crate) type MassPart = (f64, Vector3<f64>, Matrix3<f64>);

/// The parts as one rigid body: total mass, its centre and the inertia about that centre (parallel axis
/// theorem). The parts' total mass must be positive.
pub(crate) fn combine_mass_parts(parts: &[MassPart]) -> MassPart {
    let mass: f64 = parts.iter().map(|p| p.0).sum();
    let com = parts.iter().map(|p| p.1 * p.0).sum::<Vector3<f64>>() / mass;
    let mut inertia = Matrix3::zeros();
    for (m, c, i) in parts {
        let d = c - com;
        inertia += i + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * *m;
    }
    (mass, com, inertia)
}
const MIN_INERTIA: f64 = 1e-6;

impl RobotSpec {
    /// Builds the bodies of `tree`. Joints named in `frozen` (with their value) are welded at that value, as
    /// are mimic joints whose leader is frozen; so are fixed joints. Mesh collision shapes are skipped (with a
    /// warning): the robot models use primitives.
    pub fn from_tree(tree: &KinematicTree, frozen: &HashMap<String, f64>) -> Result<Self, PhysicsError> {
        let err = |message: String| PhysicsError::Robot { robot: tree.name().to_string(), message };
        let links = tree.links();
        let joints = tree.joints();
        // Which body each link belongs to and its pose in that body.
        let mut link_body: Vec<(usize, Isometry3<f64>)> = Vec::with_capacity(links.len());
        let mut bodies: Vec<RobotBody> = Vec::new();
        // Mass parts per body: (m, c, I about c in body axes) of each URDF inertial.
        let mut mass_parts: Vec<Vec<MassPart>> = Vec::new();
        let mut under_prismatic: Vec<bool> = Vec::with_capacity(links.len());
        for (li, link) in links.iter().enumerate() {
            let (body, t_body_link, prismatic_above) = match link.parent_joint {
                None => {
                    bodies.push(RobotBody {
                        name: link.name.clone(),
                        links: Vec::new(),
                        parent: None,
                        joint: None,
                        mass: 0.0,
                        com: Vector3::zeros(),
                        inertia: Matrix3::zeros(),
                        collisions: Vec::new(),
                        role: BodyRole::Base,
                    });
                    mass_parts.push(Vec::new());
                    (bodies.len() - 1, Isometry3::identity(), false)
                }
                Some(ji) => {
                    let joint = &joints[ji];
                    let parent = joint.parent.0;
                    if parent >= li {
                        return Err(err(format!("link '{}' comes before its parent", link.name)));
                    }
                    let (parent_body, t_pb_parent) = link_body[parent];
                    let prismatic_above = under_prismatic[parent];
                    let frozen_value = frozen.get(&joint.name).copied().or_else(|| {
                        joint.mimic.and_then(|m| {
                            let leader = tree.joint_names().get(m.leader_q).map(|s| s.to_string())?;
                            frozen.get(&leader).map(|v| m.multiplier * v + m.offset)
                        })
                    });
                    let moving = match (joint.kind, frozen_value) {
                        (JointKind::Fixed, _) | (_, Some(_)) => None,
                        (JointKind::Revolute, None) => Some(MovingJointKind::Revolute),
                        (JointKind::Prismatic, None) => Some(MovingJointKind::Prismatic),
                    };
                    match moving {
                        None => {
                            let t = t_pb_parent * joint.t_parent_child(frozen_value.unwrap_or(0.0));
                            (parent_body, t, prismatic_above)
                        }
                        Some(kind) => {
                            let mimic = match joint.mimic {
                                None => None,
                                Some(m) => Some(MimicSpec {
                                    leader: tree
                                        .joint_names()
                                        .get(m.leader_q)
                                        .ok_or_else(|| {
                                            err(format!("joint '{}' mimics a missing joint", joint.name))
                                        })?
                                        .to_string(),
                                    multiplier: m.multiplier,
                                    offset: m.offset,
                                }),
                            };
                            let lim = joint.limits;
                            if lim.lower.is_nan() || lim.upper.is_nan() || lim.lower > lim.upper {
                                return Err(err(format!("joint '{}' has lower > upper limit", joint.name)));
                            }
                            let is_finger = prismatic_above || kind == MovingJointKind::Prismatic;
                            bodies.push(RobotBody {
                                name: link.name.clone(),
                                links: Vec::new(),
                                parent: Some(parent_body),
                                joint: Some(RobotJoint {
                                    name: joint.name.clone(),
                                    kind,
                                    t_parent_joint: t_pb_parent * joint.t_parent_joint,
                                    axis: joint.axis,
                                    lower: lim.lower,
                                    upper: lim.upper,
                                    velocity: lim.velocity,
                                    effort: lim.effort,
                                    mimic,
                                }),
                                mass: 0.0,
                                com: Vector3::zeros(),
                                inertia: Matrix3::zeros(),
                                collisions: Vec::new(),
                                role: if is_finger { BodyRole::Finger } else { BodyRole::Arm },
                            });
                            mass_parts.push(Vec::new());
                            (bodies.len() - 1, Isometry3::identity(), is_finger)
                        }
                    }
                }
            };
            link_body.push((body, t_body_link));
            under_prismatic.push(prismatic_above || bodies[body].role == BodyRole::Finger);
            let b = &mut bodies[body];
            b.links.push((link.name.clone(), t_body_link));
            for g in &link.collisions {
                let t = t_body_link * g.t_link_geometry;
                let geometry = match &g.shape {
                    Shape::Box { size } => ConvexGeometry::Box { half_extents: size * 0.5 },
                    Shape::Cylinder { radius, length } => {
                        ConvexGeometry::Cylinder { radius: *radius, half_length: length * 0.5 }
                    }
                    Shape::Sphere { radius } => ConvexGeometry::Sphere { radius: *radius },
                    Shape::Capsule { radius, length } => {
                        ConvexGeometry::Capsule { radius: *radius, half_length: length * 0.5 }
                    }
                    Shape::Mesh { filename, .. } => {
                        tracing::warn!(link = %link.name, file = %filename, "mesh collision skipped in physics");
                        continue;
                    }
                };
                b.collisions.push((link.name.clone(), ConvexPiece::new(t, geometry)));
            }
            if let Some(inertial) = &link.inertial {
                if inertial.mass < 0.0 || !inertial.mass.is_finite() {
                    return Err(err(format!("link '{}' has mass {}", link.name, inertial.mass)));
                }
                let t_body_com = t_body_link * inertial.t_link_com;
                let r = t_body_com.rotation.to_rotation_matrix();
                let i_body = r.matrix() * inertial.inertia * r.matrix().transpose();
                mass_parts[body].push((inertial.mass, t_body_com.translation.vector, i_body));
            }
        }
        for (b, parts) in bodies.iter_mut().zip(&mass_parts) {
            let mass: f64 = parts.iter().map(|p| p.0).sum();
            if mass <= 0.0 {
                b.mass = MIN_MASS;
                b.com = Vector3::zeros();
                b.inertia = Matrix3::identity() * MIN_INERTIA;
                continue;
            }
            let (_, com, mut inertia) = combine_mass_parts(parts);
            // Keep every principal moment above the floor (a point-mass link has zero inertia).
            inertia += Matrix3::identity() * MIN_INERTIA;
            b.mass = mass.max(MIN_MASS);
            b.com = com;
            b.inertia = inertia;
        }
        Ok(Self { name: tree.name().to_string(), bodies })
    }

    /// Names of the moving joints, in body order.
    pub fn joint_names(&self) -> Vec<&str> {
        self.bodies.iter().filter_map(|b| b.joint.as_ref().map(|j| j.name.as_str())).collect()
    }

    /// The body whose joint is `name`.
    pub fn body_of_joint(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.joint.as_ref().is_some_and(|j| j.name == name))
    }

    /// The body that holds URDF link `name` and the link's pose in it.
    pub fn body_of_link(&self, name: &str) -> Option<(usize, Isometry3<f64>)> {
        self.bodies
            .iter()
            .enumerate()
            .find_map(|(i, b)| b.links.iter().find(|(n, _)| n == name).map(|(_, t)| (i, *t)))
    }
}
