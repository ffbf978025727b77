//! URDF text to a validated [`KinematicTree`].

use std::collections::{HashMap, VecDeque};
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::RobotError;
use crate::kinematics::{
    Inertial, Joint, JointKind, JointLimits, KinematicTree, Link, LinkGeometry, LinkId, Mimic, Shape,
};

impl KinematicTree {
    /// Parses URDF text. `source` names it in errors (a file path or e.g. `"embedded:iiwa14.urdf"`).
    ///
    /// # Errors
    /// Any [`RobotError`] of the loading family: parse errors, duplicate or missing links/joints, several
    /// roots, cycles, bad limits, axes or mimics, unsupported joint types, bad inertials or geometry.
    pub fn from_urdf_str(xml: &str, source: &str) -> Result<Self, RobotError> {
        let robot = urdf_rs::read_from_string(xml)
            .map_err(|e| RobotError::Parse { source_name: source.to_string(), message: e.to_string() })?;
        build(&robot, source)
    }

    /// Reads and parses a URDF file; errors name the path.
    ///
    /// # Errors
    /// [`RobotError::Io`] when the file cannot be read, otherwise as [`KinematicTree::from_urdf_str`].
    pub fn from_urdf_file(path: &Path) -> Result<Self, RobotError> {
        let name = path.display().to_string();
        let xml =
            std::fs::read_to_string(path).map_err(|error| RobotError::Io { path: name.clone(), error })?;
        Self::from_urdf_str(&xml, &name)
    }
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(r, pi, ya))
}

fn finite_nonneg(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

fn shape(g: &urdf_rs::Geometry, bad: &dyn Fn(String) -> RobotError) -> Result<Shape, RobotError> {
    let check = |name: &str, v: f64| {
        if finite_nonneg(v) {
            Ok(v)
        } else {
            Err(bad(format!("{name} = {v}")))
        }
    };
    Ok(match g {
        urdf_rs::Geometry::Box { size } => {
            for (axis, &v) in ["x", "y", "z"].iter().zip(size.0.iter()) {
                check(&format!("box size {axis}"), v)?;
            }
            Shape::Box { size: Vector3::from(size.0) }
        }
        urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
            radius: check("cylinder radius", *radius)?,
            length: check("cylinder length", *length)?,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
            radius: check("capsule radius", *radius)?,
            length: check("capsule length", *length)?,
        },
        urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: check("sphere radius", *radius)? },
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let scale = scale.map_or(Vector3::new(1.0, 1.0, 1.0), |s| Vector3::from(s.0));
            if scale.iter().any(|v| !v.is_finite()) {
                return Err(bad(format!("mesh scale {scale:?}")));
            }
            Shape::Mesh { filename: filename.clone(), scale }
        }
    })
}

fn inertial(link: &urdf_rs::Link, source: &str) -> Result<Option<Inertial>, RobotError> {
    let i = &link.inertial;
    let m = i.mass.value;
    let t = &i.inertia;
    let inertia = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
    let bad = |reason: String| RobotError::BadInertial {
        source_name: source.to_string(),
        link: link.name.clone(),
        reason,
    };
    if m == 0.0 && inertia.iter().all(|&v| v == 0.0) {
        return Ok(None); // no <inertial> (urdf-rs fills zeros)
    }
    if !finite_nonneg(m) {
        return Err(bad(format!("mass {m}")));
    }
    if inertia.iter().any(|v| !v.is_finite()) || t.ixx < 0.0 || t.iyy < 0.0 || t.izz < 0.0 {
        return Err(bad(format!("inertia ixx {} iyy {} izz {}", t.ixx, t.iyy, t.izz)));
    }
    Ok(Some(Inertial { mass: m, t_link_com: pose(&i.origin), inertia }))
}

fn convert_link(
    link: &urdf_rs::Link,
    materials: &HashMap<&str, [f64; 4]>,
    source: &str,
) -> Result<Link, RobotError> {
    let bad = |element: &'static str| {
        move |reason: String| RobotError::BadGeometry {
            source_name: source.to_string(),
            link: link.name.clone(),
            element,
            reason,
        }
    };
    let visuals = link
        .visual
        .iter()
        .map(|v| {
            let rgba = v.material.as_ref().and_then(|m| {
                m.color.as_ref().map(|c| c.rgba.0).or_else(|| materials.get(m.name.as_str()).copied())
            });
            Ok(LinkGeometry {
                t_link_geometry: pose(&v.origin),
                shape: shape(&v.geometry, &bad("visual"))?,
                rgba,
            })
        })
        .collect::<Result<Vec<_>, RobotError>>()?;
    let collisions = link
        .collision
        .iter()
        .map(|c| {
            Ok(LinkGeometry {
                t_link_geometry: pose(&c.origin),
                shape: shape(&c.geometry, &bad("collision"))?,
                rgba: None,
            })
        })
        .collect::<Result<Vec<_>, RobotError>>()?;
    Ok(Link {
        name: link.name.clone(),
        visuals,
        collisions,
        inertial: inertial(link, source)?,
        parent_joint: None,
    })
}

fn joint_kind_and_limits(j: &urdf_rs::Joint, source: &str) -> Result<(JointKind, JointLimits), RobotError> {
    use urdf_rs::JointType as T;
    let l = &j.limit;
    let bad = |reason: String| RobotError::BadLimits {
        source_name: source.to_string(),
        joint: j.name.clone(),
        reason,
    };
    let check = |lower: f64, upper: f64| -> Result<JointLimits, RobotError> {
        if lower.is_nan() || upper.is_nan() || lower > upper {
            return Err(bad(format!("lower {lower} > upper {upper}")));
        }
        if !finite_nonneg(l.velocity) {
            return Err(bad(format!("velocity {}", l.velocity)));
        }
        if !finite_nonneg(l.effort) {
            return Err(bad(format!("effort {}", l.effort)));
        }
        Ok(JointLimits { lower, upper, velocity: l.velocity, effort: l.effort })
    };
    let zero = JointLimits { lower: 0.0, upper: 0.0, velocity: 0.0, effort: 0.0 };
    match j.joint_type {
        T::Fixed => Ok((JointKind::Fixed, zero)),
        T::Revolute => Ok((JointKind::Revolute, check(l.lower, l.upper)?)),
        T::Continuous => Ok((JointKind::Revolute, check(f64::NEG_INFINITY, f64::INFINITY)?)),
        T::Prismatic => Ok((JointKind::Prismatic, check(l.lower, l.upper)?)),
        ref other => Err(RobotError::UnsupportedJointType {
            source_name: source.to_string(),
            joint: j.name.clone(),
            kind: format!("{other:?}").to_lowercase(),
        }),
    }
}

/// Validates the parsed robot and orders it parents-first (breadth-first from the root).
fn build(robot: &urdf_rs::Robot, source: &str) -> Result<KinematicTree, RobotError> {
    let src = || source.to_string();
    if robot.links.is_empty() {
        return Err(RobotError::NoLinks { source_name: src() });
    }
    let mut by_name: HashMap<&str, usize> = HashMap::new();
    for (i, l) in robot.links.iter().enumerate() {
        if by_name.insert(l.name.as_str(), i).is_some() {
            return Err(RobotError::DuplicateLink { source_name: src(), link: l.name.clone() });
        }
    }
    let mut joint_by_name: HashMap<&str, usize> = HashMap::new();
    let mut parent_of: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (ji, j) in robot.joints.iter().enumerate() {
        if joint_by_name.insert(j.name.as_str(), ji).is_some() {
            return Err(RobotError::DuplicateJoint { source_name: src(), joint: j.name.clone() });
        }
        let find = |role: &'static str, name: &str| {
            by_name.get(name).copied().ok_or_else(|| RobotError::MissingLink {
                source_name: src(),
                joint: j.name.clone(),
                role,
                link: name.to_string(),
            })
        };
        let p = find("parent", &j.parent.link)?;
        let c = find("child", &j.child.link)?;
        if let Some(first) = parent_of[c] {
            return Err(RobotError::MultipleParents {
                source_name: src(),
                link: j.child.link.clone(),
                first: robot.joints[first].name.clone(),
                second: j.name.clone(),
            });
        }
        parent_of[c] = Some(ji);
        children[p].push(ji);
    }
    let roots: Vec<usize> = (0..robot.links.len()).filter(|&i| parent_of[i].is_none()).collect();
    match roots.len() {
        0 => return Err(RobotError::Cycle { source_name: src(), link: robot.links[0].name.clone() }),
        1 => {}
        _ => {
            return Err(RobotError::MultipleRoots {
                source_name: src(),
                roots: roots.iter().map(|&i| robot.links[i].name.clone()).collect(),
            })
        }
    }

    // Breadth-first order; joint k of the result is the parent joint of link k + 1.
    let mut link_order = Vec::with_capacity(robot.links.len());
    let mut joint_order = Vec::with_capacity(robot.joints.len());
    let mut queue = VecDeque::from([roots[0]]);
    while let Some(l) = queue.pop_front() {
        link_order.push(l);
        for &ji in &children[l] {
            joint_order.push(ji);
            queue.push_back(by_name[robot.joints[ji].child.link.as_str()]);
        }
    }
    if link_order.len() != robot.links.len() {
        let mut seen = vec![false; robot.links.len()];
        link_order.iter().for_each(|&l| seen[l] = true);
        let lost = seen.iter().position(|s| !s).unwrap_or(0);
        return Err(RobotError::Cycle { source_name: src(), link: robot.links[lost].name.clone() });
    }
    let mut new_link_index = vec![0; robot.links.len()];
    for (new, &old) in link_order.iter().enumerate() {
        new_link_index[old] = new;
    }
    let mut new_joint_index = vec![0; robot.joints.len()];
    for (new, &old) in joint_order.iter().enumerate() {
        new_joint_index[old] = new;
    }

    let materials: HashMap<&str, [f64; 4]> = robot
        .materials
        .iter()
        .filter_map(|m| m.color.as_ref().map(|c| (m.name.as_str(), c.rgba.0)))
        .collect();
    let mut links = link_order
        .iter()
        .map(|&old| convert_link(&robot.links[old], &materials, source))
        .collect::<Result<Vec<_>, _>>()?;

    // Joints in order, actuated ones numbered; mimics resolved afterwards (leaders may come later).
    let mut joints = Vec::with_capacity(joint_order.len());
    let mut next_q = 0;
    for &old in &joint_order {
        let j = &robot.joints[old];
        let (kind, limits) = joint_kind_and_limits(j, source)?;
        let a = Vector3::from(j.axis.xyz.0);
        let axis = if kind == JointKind::Fixed {
            Unit::try_new(a, 1e-12).unwrap_or(Vector3::z_axis())
        } else {
            let n = a.norm();
            if !n.is_finite() || n < 1e-9 {
                return Err(RobotError::BadAxis {
                    source_name: src(),
                    joint: j.name.clone(),
                    axis: j.axis.xyz.0,
                });
            }
            Unit::new_normalize(a)
        };
        let q_index = (kind != JointKind::Fixed && j.mimic.is_none()).then(|| {
            next_q += 1;
            next_q - 1
        });
        let child = new_link_index[by_name[j.child.link.as_str()]];
        links[child].parent_joint = Some(joints.len());
        joints.push(Joint {
            name: j.name.clone(),
            kind,
            parent: LinkId(new_link_index[by_name[j.parent.link.as_str()]]),
            child: LinkId(child),
            t_parent_joint: pose(&j.origin),
            axis,
            limits,
            q_index,
            mimic: None,
        });
    }
    for &old in &joint_order {
        let j = &robot.joints[old];
        if j.mimic.is_some() {
            let mimic = resolve_mimic(robot, &joint_by_name, old, source)?;
            let leader_q = joints[new_joint_index[mimic.0]].q_index.expect("leader is actuated");
            joints[new_joint_index[old]].mimic =
                Some(Mimic { leader_q, multiplier: mimic.1, offset: mimic.2 });
        }
    }
    Ok(KinematicTree::from_parts(robot.name.clone(), links, joints))
}

/// Follows a mimic chain to an actuated joint: returns (leader's original index, multiplier, offset).
fn resolve_mimic(
    robot: &urdf_rs::Robot,
    joint_by_name: &HashMap<&str, usize>,
    start: usize,
    source: &str,
) -> Result<(usize, f64, f64), RobotError> {
    let (mut multiplier, mut offset) = (1.0, 0.0);
    let mut current = start;
    for _ in 0..=robot.joints.len() {
        let j = &robot.joints[current];
        let Some(m) = &j.mimic else {
            return Ok((current, multiplier, offset));
        };
        let bad = |reason: &str| RobotError::BadMimic {
            source_name: source.to_string(),
            joint: j.name.clone(),
            leader: m.joint.clone(),
            reason: reason.to_string(),
        };
        if j.joint_type == urdf_rs::JointType::Fixed {
            return Err(bad("a fixed joint cannot mimic"));
        }
        let leader = *joint_by_name.get(m.joint.as_str()).ok_or_else(|| bad("no joint of that name"))?;
        if robot.joints[leader].joint_type == urdf_rs::JointType::Fixed {
            return Err(bad("the leader is a fixed joint"));
        }
        let (mm, mo) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
        if !mm.is_finite() || !mo.is_finite() {
            return Err(bad("multiplier and offset must be finite"));
        }
        // value = mm * leader + mo, and the leader's value = multiplier' * q + offset'.
        offset += multiplier * mo;
        multiplier *= mm;
        current = leader;
    }
    let j = &robot.joints[start];
    Err(RobotError::BadMimic {
        source_name: source.to_string(),
        joint: j.name.clone(),
        leader: j.mimic.as_ref().map(|m| m.joint.clone()).unwrap_or_default(),
        reason: "mimic loop".to_string(),
    })
}
