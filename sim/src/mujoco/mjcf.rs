//! The MJCF of a [`WorldSpec`]: the robot's bodies and joints (limits, armature, gravity compensation), one
//! servo actuator per arm joint and a velocity/force-limited gripper actuator, the objects as bodies with the
//! same mass, friction and convex pieces as the rapier world, and the floor.
//!
//! Every geom is named `g<n>`; [`Mjcf::geom_owner`] maps `n` to the owner (robot link, object, floor) that
//! contacts are reported for, with the same [`Owner`] list the rapier world builds.

use std::fmt::Write as _;

use nalgebra::{Isometry3, Matrix3, Vector3};

use crate::physics::robot::MovingJointKind;
use crate::physics::world::{Owner, OwnerKind};
use crate::physics::{ConvexGeometry, ConvexPiece, PhysicsError, PhysicsParams, WorldSpec};

/// Collision bitmasks (MuJoCo collides two geoms when `contype_a & conaffinity_b` or the reverse is
/// non-zero): the robot touches objects and static geometry, never itself; objects touch everything; static
/// geometry touches robot and objects. The same filter as the rapier world's interaction groups.
const ROBOT_BITS: (u32, u32) = (1, 2);
const OBJECT_BITS: (u32, u32) = (2, 7);
const STATIC_BITS: (u32, u32) = (4, 3);

/// Contact stiffness as MuJoCo's (time constant, damping ratio): the time constant is the shortest MuJoCo
/// accepts at the step (2 dt); a critically damped contact like the rapier world's.
fn contact_solref(params: &PhysicsParams) -> (f64, f64) {
    (2.0 * params.dt, params.contact_damping_ratio.max(1.0))
}

/// The generated model with its bookkeeping.
#[derive(Clone, Debug)]
pub struct Mjcf {
    /// The MJCF document.
    pub xml: String,
    /// Owner of geom `g<n>`, by `n` (index into [`Self::owners`]).
    pub geom_owner: Vec<usize>,
    /// Owners of collision geometry, in the rapier world's order (robot links, objects, floor).
    pub owners: Vec<Owner>,
    /// MJCF body name of each robot body (spec order).
    pub robot_body_names: Vec<String>,
    /// MJCF body name of each object (spec order).
    pub object_body_names: Vec<String>,
    /// Names of the arm joints with a servo, in spec order (the actuators `servo/<joint>` in this order come
    /// first in the actuator list).
    pub arm_joints: Vec<String>,
    /// Name of the actuated gripper joint, when the robot has one (its actuator comes last).
    pub gripper_joint: Option<String>,
}

fn f(x: f64) -> String {
    // 17 significant digits: the MJCF carries the spec's numbers exactly.
    format!("{x:.17e}")
}

fn v3(v: &Vector3<f64>) -> String {
    format!("{} {} {}", f(v.x), f(v.y), f(v.z))
}

/// `pos="…" quat="…"` of a pose (MuJoCo quaternions are w x y z).
fn pose_attrs(t: &Isometry3<f64>) -> String {
    let q = t.rotation.quaternion();
    format!("pos=\"{}\" quat=\"{} {} {} {}\"", v3(&t.translation.vector), f(q.w), f(q.i), f(q.j), f(q.k))
}

/// Escapes a name for an XML attribute.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('"', "&quot;").replace('<', "&lt;").replace('>', "&gt;")
}

struct Builder {
    assets: String,
    geom_owner: Vec<usize>,
    meshes: usize,
}

impl Builder {
    /// One geom for a convex piece. `extra`: further attributes (friction, bits, density).
    fn geom(&mut self, piece: &ConvexPiece, owner: usize, extra: &str, out: &mut String, depth: usize) {
        let n = self.geom_owner.len();
        self.geom_owner.push(owner);
        let pose = pose_attrs(&piece.t_body_piece);
        let shape = match &piece.geometry {
            ConvexGeometry::Box { half_extents } => format!("type=\"box\" size=\"{}\"", v3(half_extents)),
            // MuJoCo's cylinders and capsules run along z like ours; size = radius, half length.
            ConvexGeometry::Cylinder { radius, half_length } => {
                format!("type=\"cylinder\" size=\"{} {}\"", f(*radius), f(*half_length))
            }
            // A capsule without a segment is a sphere (MuJoCo rejects a zero half length).
            ConvexGeometry::Capsule { radius, half_length } if *half_length <= 0.0 => {
                format!("type=\"sphere\" size=\"{}\"", f(*radius))
            }
            ConvexGeometry::Capsule { radius, half_length } => {
                format!("type=\"capsule\" size=\"{} {}\"", f(*radius), f(*half_length))
            }
            ConvexGeometry::Sphere { radius } => format!("type=\"sphere\" size=\"{}\"", f(*radius)),
            ConvexGeometry::Hull { points } => {
                // MuJoCo collides with the convex hull of a mesh's vertices: the same hull as parry's.
                let name = format!("hull{}", self.meshes);
                self.meshes += 1;
                let mut vertex = String::with_capacity(points.len() * 60);
                for p in points {
                    let _ = write!(vertex, "{} {} {} ", f(p.x), f(p.y), f(p.z));
                }
                let _ = writeln!(self.assets, "    <mesh name=\"{name}\" vertex=\"{}\"/>", vertex.trim_end());
                format!("type=\"mesh\" mesh=\"{name}\"")
            }
        };
        let _ = writeln!(out, "{:w$}<geom name=\"g{n}\" {shape} {pose} {extra}/>", "", w = depth * 2);
    }
}

/// What the robot's nested bodies are written from.
struct RobotXml<'a> {
    spec: &'a WorldSpec,
    params: &'a PhysicsParams,
    children: &'a [Vec<usize>],
    names: &'a [String],
    gravcomp: &'a str,
}

/// Owner of a robot link's geoms: first come first served, like the rapier world.
fn link_owner(spec: &WorldSpec, link: &str, body: usize, owners: &mut Vec<Owner>) -> usize {
    let pad = spec.pad_links.iter().any(|p| p == link);
    match owners.iter().position(|o| o.name == link) {
        Some(i) => i,
        None => {
            owners.push(Owner { name: link.to_string(), kind: OwnerKind::Robot { body, pad } });
            owners.len() - 1
        }
    }
}

impl RobotXml<'_> {
    /// Writes body `i` and its subtree at indentation `depth`, depth first.
    fn emit(&self, i: usize, depth: usize, b: &mut Builder, owners: &mut Vec<Owner>, out: &mut String) {
        let (spec, params, children, names, gravcomp) =
            (self.spec, self.params, self.children, self.names, self.gravcomp);
        let body = &spec.robot.bodies[i];
        let pad_ind = " ".repeat(depth * 2);
        let t = match &body.joint {
            Some(j) => j.t_parent_joint,
            None => spec.t_world_robot,
        };
        let _ = writeln!(out, "{pad_ind}<body name=\"{}\" {}{gravcomp}>", esc(&names[i]), pose_attrs(&t));
        let _ = writeln!(
            out,
            "{pad_ind}  <inertial pos=\"{}\" mass=\"{}\" fullinertia=\"{}\"/>",
            v3(&body.com),
            f(body.mass),
            full_inertia(&body.inertia)
        );
        if let Some(j) = &body.joint {
            let (kind, armature) = match (j.kind, &j.mimic) {
                (MovingJointKind::Revolute, None) => ("hinge", params.arm_armature),
                (MovingJointKind::Revolute, Some(_)) => ("hinge", 0.0),
                (MovingJointKind::Prismatic, _) => ("slide", 0.0),
            };
            let range = if j.lower.is_finite() && j.upper.is_finite() {
                format!(
                    " limited=\"true\" range=\"{} {}\" solreflimit=\"{} 1\"",
                    f(j.lower),
                    f(j.upper),
                    f(2.0 * params.dt)
                )
            } else {
                " limited=\"false\"".to_string()
            };
            let _ = writeln!(
                out,
                "{pad_ind}  <joint name=\"{}\" type=\"{kind}\" axis=\"{}\" armature=\"{}\" damping=\"0\"{range}/>",
                esc(&j.name),
                v3(&j.axis),
                f(armature)
            );
        }
        for (link, piece) in &body.collisions {
            let owner = link_owner(self.spec, link, i, owners);
            let pad = spec.pad_links.iter().any(|p| p == link);
            let mu = if pad { params.pad_friction } else { params.robot_friction };
            // Pads get torsional friction (condim 4) so that a two-pad grasp resists the object turning
            // about the closing axis, as the rapier pads' patch of contact points does.
            let condim = if pad { 4 } else { 3 };
            let extra = format!(
                "contype=\"{}\" conaffinity=\"{}\" condim=\"{condim}\" friction=\"{} 0.005 0.0001\"",
                ROBOT_BITS.0,
                ROBOT_BITS.1,
                f(mu)
            );
            b.geom(piece, owner, &extra, out, depth + 1);
        }
        for &c in &children[i] {
            self.emit(c, depth + 1, b, owners, out);
        }
        let _ = writeln!(out, "{pad_ind}</body>");
    }
}

/// `fullinertia` of a symmetric inertia matrix: ixx iyy izz ixy ixz iyz.
fn full_inertia(i: &Matrix3<f64>) -> String {
    format!(
        "{} {} {} {} {} {}",
        f(i[(0, 0)]),
        f(i[(1, 1)]),
        f(i[(2, 2)]),
        f(i[(0, 1)]),
        f(i[(0, 2)]),
        f(i[(1, 2)])
    )
}

/// Builds the MJCF of `spec` under `params` (step, gravity, servo gains are set per step by the world,
/// friction, grip force, armature, gravity compensation). Errors name the robot body or object at fault.
pub fn build_mjcf(spec: &WorldSpec, params: &PhysicsParams) -> Result<Mjcf, PhysicsError> {
    params.validate()?;
    let robot_err = |message: String| PhysicsError::Robot { robot: spec.robot.name.clone(), message };
    let bodies = &spec.robot.bodies;
    if bodies.is_empty() {
        return Err(robot_err("no bodies".into()));
    }
    let mut owners: Vec<Owner> = Vec::new();
    let mut b = Builder { assets: String::new(), geom_owner: Vec::new(), meshes: 0 };
    let (sr_t, sr_d) = contact_solref(params);

    // --- robot: bodies nested under their parents ---
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); bodies.len()];
    for (i, body) in bodies.iter().enumerate() {
        match body.parent {
            Some(p) if p < i => children[p].push(i),
            Some(_) => return Err(robot_err(format!("body '{}' comes before its parent", body.name))),
            None if i != 0 => return Err(robot_err(format!("body '{}' has no parent", body.name))),
            None => {}
        }
    }
    let robot_body_names: Vec<String> = bodies.iter().map(|x| format!("robot/{}", x.name)).collect();
    let mut arm_joints = Vec::new();
    let mut gripper_joint: Option<String> = None;
    let mut equalities = String::new();
    for body in bodies {
        if let Some(j) = &body.joint {
            match (j.kind, &j.mimic) {
                (MovingJointKind::Revolute, None) => arm_joints.push(j.name.clone()),
                (MovingJointKind::Prismatic, None) if gripper_joint.is_none() => {
                    gripper_joint = Some(j.name.clone())
                }
                (MovingJointKind::Prismatic, Some(m)) => {
                    // follower = multiplier * leader + offset
                    let _ = writeln!(
                        equalities,
                        "    <joint joint1=\"{}\" joint2=\"{}\" polycoef=\"{} {} 0 0 0\" solref=\"{} 1\"/>",
                        esc(&j.name),
                        esc(&m.leader),
                        f(m.offset),
                        f(m.multiplier),
                        f(sr_t)
                    );
                }
                _ => return Err(robot_err(format!("joint '{}': unsupported joint arrangement", j.name))),
            }
        }
    }
    let gravcomp = if params.gravity_compensation { " gravcomp=\"1\"" } else { "" };
    let mut robot_xml = String::new();
    // Nested bodies, depth first from the root.
    let ctx = RobotXml { spec, params, children: &children, names: &robot_body_names, gravcomp };
    ctx.emit(0, 2, &mut b, &mut owners, &mut robot_xml);

    // --- objects ---
    let mut objects_xml = String::new();
    let mut object_body_names = Vec::with_capacity(spec.objects.len());
    for (i, o) in spec.objects.iter().enumerate() {
        o.validate()?;
        let owner = owners.len();
        owners.push(Owner { name: o.name.clone(), kind: OwnerKind::Object(i) });
        let name = format!("object/{}", o.name);
        let _ = writeln!(objects_xml, "    <body name=\"{}\" {}>", esc(&name), pose_attrs(&o.t_world_object));
        let volume: f64 = o.pieces.iter().map(|p| p.volume()).sum();
        if !o.is_static {
            if volume <= 0.0 {
                return Err(PhysicsError::Object { object: o.name.clone(), message: "zero volume".into() });
            }
            let _ = writeln!(objects_xml, "      <freejoint name=\"{}\"/>", esc(&format!("free/{}", o.name)));
        }
        // Uniform density over the pieces, as in the rapier world: the same mass and (up to MuJoCo's own
        // hull volumes) the same inertia.
        let density = if o.is_static { 0.0 } else { o.mass_kg / volume };
        let bits = if o.is_static { STATIC_BITS } else { OBJECT_BITS };
        let extra = format!(
            "contype=\"{}\" conaffinity=\"{}\" friction=\"{} 0.005 0.0001\" density=\"{}\"",
            bits.0,
            bits.1,
            f(o.friction),
            f(density)
        );
        for p in &o.pieces {
            if let ConvexGeometry::Hull { points } = &p.geometry {
                if points.len() < 4 || p.volume() <= 0.0 {
                    return Err(PhysicsError::Object {
                        object: o.name.clone(),
                        message: "degenerate convex piece".into(),
                    });
                }
            }
            b.geom(p, owner, &extra, &mut objects_xml, 3);
        }
        let _ = writeln!(objects_xml, "    </body>");
        object_body_names.push(name);
    }
    let mut floor_xml = String::new();
    if spec.floor {
        let owner = owners.len();
        owners.push(Owner { name: "floor".into(), kind: OwnerKind::Floor });
        let n = b.geom_owner.len();
        b.geom_owner.push(owner);
        let _ = writeln!(
            floor_xml,
            "    <geom name=\"g{n}\" type=\"plane\" size=\"20 20 0.1\" contype=\"{}\" conaffinity=\"{}\" friction=\"{} 0.005 0.0001\"/>",
            STATIC_BITS.0,
            STATIC_BITS.1,
            f(params.floor_friction)
        );
    }

    // --- actuators: gains are rewritten every step by the world (see `world.rs`) ---
    let mut actuators = String::new();
    for name in &arm_joints {
        let bi = spec.robot.body_of_joint(name).unwrap_or(0);
        let effort = bodies[bi].joint.as_ref().map_or(0.0, |j| j.effort);
        let _ = writeln!(
            actuators,
            "    <general name=\"servo/{}\" joint=\"{}\" gaintype=\"fixed\" biastype=\"affine\" gainprm=\"0\" biasprm=\"0 0 0\" forcelimited=\"true\" forcerange=\"{} {}\"/>",
            esc(name),
            esc(name),
            f(-effort),
            f(effort)
        );
    }
    if let Some(g) = &gripper_joint {
        let leader_name = g.clone();
        let has_follower = bodies.iter().any(|x| {
            x.joint.as_ref().and_then(|j| j.mimic.as_ref()).is_some_and(|m| m.leader == leader_name)
        });
        // As in the rapier world: the coupling shares the actuator force between the fingers, so the actuator
        // gives twice the pad force.
        let max_force = if has_follower { 2.0 } else { 1.0 } * params.grip_force_n;
        let _ = writeln!(
            actuators,
            "    <general name=\"gripper\" joint=\"{}\" gaintype=\"fixed\" biastype=\"affine\" gainprm=\"{kv}\" biasprm=\"0 0 -{kv}\" forcelimited=\"true\" forcerange=\"{} {}\"/>",
            esc(g),
            f(-max_force),
            f(max_force),
            kv = f(GRIPPER_KV)
        );
    }

    let mut xml = String::new();
    let _ = writeln!(xml, "<mujoco model=\"{}\">", esc(&spec.robot.name));
    let _ = writeln!(xml, "  <compiler angle=\"radian\" inertiafromgeom=\"auto\" autolimits=\"true\"/>");
    let _ = writeln!(
        xml,
        "  <option timestep=\"{}\" gravity=\"0 0 {}\" integrator=\"implicitfast\" cone=\"elliptic\" impratio=\"10\" solver=\"Newton\" iterations=\"50\" tolerance=\"1e-10\">",
        f(params.dt),
        f(params.gravity_z)
    );
    // Several contact points per convex pair (mesh-mesh and mesh-box give one otherwise): resting
    // objects and pad contacts need patches, not points.
    let _ = writeln!(xml, "    <flag multiccd=\"enable\"/>");
    let _ = writeln!(xml, "  </option>");
    let _ = writeln!(xml, "  <default>");
    let _ = writeln!(
        xml,
        "    <geom solref=\"{} {}\" solimp=\"0.95 0.99 0.0005 0.5 2\" margin=\"0\" gap=\"0\"/>",
        f(sr_t),
        f(sr_d)
    );
    let _ = writeln!(xml, "  </default>");
    let _ = writeln!(xml, "  <asset>\n{}  </asset>", b.assets);
    let _ = writeln!(xml, "  <worldbody>\n{floor_xml}{robot_xml}{objects_xml}  </worldbody>");
    if !equalities.is_empty() {
        let _ = writeln!(xml, "  <equality>\n{equalities}  </equality>");
    }
    if !actuators.is_empty() {
        let _ = writeln!(xml, "  <actuator>\n{actuators}  </actuator>");
    }
    let _ = writeln!(xml, "</mujoco>");
    Ok(Mjcf {
        xml,
        geom_owner: b.geom_owner,
        owners,
        robot_body_names,
        object_body_names,
        arm_joints,
        gripper_joint,
    })
}

/// Velocity gain of the gripper actuator (N per m/s): stiff enough to hold the commanded finger speed, with
/// the force limit giving the grip; integrated implicitly by MuJoCo's `implicitfast`.
pub const GRIPPER_KV: f64 = 2000.0;
