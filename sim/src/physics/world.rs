//! The rapier world: the robot as a multibody with joint servos and a force-limited gripper, the objects as
//! rigid bodies, contact-force bookkeeping, and snapshots for save/restore.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Matrix3, Point3, UnitQuaternion, Vector3};
use rapier3d_f64::dynamics::{
    GenericJoint, GenericJointBuilder, ImpulseJointHandle, JointAxesMask, JointAxis, MotorModel,
    MultibodyDofCoupling, MultibodyJointHandle, RigidBodyBuilder, RigidBodyHandle, SpringCoefficients,
};
use rapier3d_f64::geometry::{
    ColliderBuilder, ColliderHandle, ContactPair, Group, InteractionGroups, InteractionTestMode,
};
use rapier3d_f64::parry::mass_properties::MassProperties;
use rapier3d_f64::pipeline::PhysicsWorld as RapierWorld;
use scenes::ObjectClass;
use serde::{Deserialize, Serialize};

use super::convert::{iso_from_rapier, iso_to_rapier, mat3_to_rapier, vec_from_rapier, vec_to_rapier};
use super::error::PhysicsError;
use super::objects::ObjectSpec;
use super::params::{
    ArmServo, PhysicsParams, RobotModel, FINGER_SYNC_DAMPING, LIMIT_LOOKAHEAD_STEPS, LIMIT_MARGIN_M,
    LIMIT_MARGIN_RAD,
};
use super::plan::{ControlPlan, GripperAction};
use super::robot::{BodyRole, MovingJointKind, RobotSpec};

mod finger_sleep;

/// Everything a world is built from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldSpec {
    /// The robot's bodies and joints.
    pub robot: RobotSpec,
    /// Pose of the robot's root body in the world (`T_world_root`).
    pub t_world_robot: Isometry3<f64>,
    /// Initial joint positions by joint name (rad or m); joints not listed start at 0 (clamped to limits).
    pub initial_positions: Vec<(String, f64)>,
    /// URDF links whose collision pieces are finger pads (pad friction, grasp bookkeeping).
    pub pad_links: Vec<String>,
    /// The objects (static ones such as the table included).
    pub objects: Vec<ObjectSpec>,
    /// Add a floor plane at z = 0.
    pub floor: bool,
}

/// Who owns a collider.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum OwnerKind {
    /// The floor plane.
    Floor,
    /// A robot link (by URDF link name); `pad` for finger pads.
    Robot {
        /// Index of the robot body.
        body: usize,
        /// A finger pad.
        pad: bool,
    },
    /// A scene object, by index in the world's object list.
    Object(usize),
}

/// A named owner of colliders; contacts are reported between owners.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Owner {
    /// URDF link name, object name or "floor".
    pub name: String,
    /// What it is.
    pub kind: OwnerKind,
}

/// Contact statistics of one pair of owners over the run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairStats {
    /// Largest total normal contact force seen in one step (N).
    pub peak_force_n: f64,
    /// First time the pair was in contact (s).
    pub first_s: f64,
    /// Last time the pair was in contact (s).
    pub last_s: f64,
}

/// A contact between two owners in the last step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactNow {
    /// First owner (index into [`PhysicsWorld::owners`]).
    pub a: usize,
    /// Second owner.
    pub b: usize,
    /// Total normal force (N).
    pub force_n: f64,
}

/// An object in the world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectEntry {
    /// Name.
    pub name: String,
    /// Class.
    pub class: ObjectClass,
    /// Fixed in the world.
    pub is_static: bool,
    /// Its body.
    pub body: RigidBodyHandle,
    /// Pose at construction (`T_world_object`).
    pub t_world_object_initial: Isometry3<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct GripperHandles {
    /// Robot body moved by the actuated finger joint.
    leader: usize,
    /// Robot body of the mimic finger.
    follower: Option<usize>,
    lower: f64,
    upper: f64,
}

/// Controller state (part of snapshots).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct ControllerState {
    plan: Option<ControlPlan>,
    /// For each plan joint, the index into `arm_joints`.
    plan_to_arm: Vec<usize>,
    /// Held targets of the arm joints when no plan covers them (rad).
    hold_q: Vec<f64>,
    /// Gripper command when no plan event applies yet.
    gripper_default: GripperAction,
    /// Per body: the inertia the spring servo's gains were last scaled by (kg·m²; 0: not yet), updated every
    /// [`SERVO_GAIN_PERIOD_STEPS`] steps.
    #[serde(default)]
    servo_inertia: Vec<f64>,
    /// Welded fingers (see [`PhysicsParams::finger_sleep`]).
    #[serde(default)]
    finger_sleep: finger_sleep::FingerSleep,
}

/// A saved world state; [`PhysicsWorld::restore`] brings it back bit for bit.
#[derive(Clone, Serialize, Deserialize)]
pub struct WorldSnapshot {
    bodies: rapier3d_f64::dynamics::RigidBodySet,
    colliders: rapier3d_f64::geometry::ColliderSet,
    impulse_joints: rapier3d_f64::dynamics::ImpulseJointSet,
    multibody_joints: rapier3d_f64::dynamics::MultibodyJointSet,
    islands: rapier3d_f64::dynamics::IslandManager,
    broad_phase: rapier3d_f64::geometry::DefaultBroadPhase,
    narrow_phase: rapier3d_f64::geometry::NarrowPhase,
    time_s: f64,
    steps: u64,
    ctrl: ControllerState,
    pair_stats: BTreeMap<(usize, usize), PairStats>,
}

/// A robot joint in rapier: a multibody link's joint or an impulse joint (see [`RobotModel`]).
#[derive(Clone, Copy, Debug)]
enum JointRef {
    Multibody(MultibodyJointHandle),
    Impulse(ImpulseJointHandle),
}

/// The physics world of one trial.
pub struct PhysicsWorld {
    rapier: RapierWorld,
    params: PhysicsParams,
    robot: RobotSpec,
    robot_bodies: Vec<RigidBodyHandle>,
    robot_joints: Vec<Option<JointRef>>,
    /// Per body with a joint: the joint frame in the parent body and in the body (rapier's frames 1 and 2,
    /// x along the axis); the joint coordinate of impulse joints is measured between them.
    joint_frames: Vec<Option<(Isometry3<f64>, Isometry3<f64>)>>,
    /// Per body: the bodies at or below it (itself first).
    subtree: Vec<Vec<usize>>,
    /// Per body: the inertia about its centre of mass in body axes used by the world (kg·m²), armature
    /// included under [`RobotModel::ImpulseJoints`].
    body_inertia: Vec<Matrix3<f64>>,
    /// Robot bodies of the arm joints (revolute, not mimic), in spec order.
    arm_joints: Vec<usize>,
    gripper: Option<GripperHandles>,
    objects: Vec<ObjectEntry>,
    owners: Vec<Owner>,
    ctrl: ControllerState,
    time_s: f64,
    steps: u64,
    pair_stats: BTreeMap<(usize, usize), PairStats>,
    contacts_now: Vec<ContactNow>,
    /// `contacts_now` does not hold the resting pairs (after construction or a restore): sum every pair.
    contacts_stale: bool,
    /// Per owner: its body is awake and dynamic (robot links always), scratch of `record_contacts`.
    owner_awake: Vec<bool>,
    /// Per owner: its colliders.
    owner_collider_handles: Vec<Vec<ColliderHandle>>,
    q_buf: Vec<f64>,
    qd_buf: Vec<f64>,
    /// Explicit servo torques were applied to robot bodies in the last step (saturated spring servos).
    servo_torques: bool,
    /// Scratch of [`Self::effective_inertia`] (rapier's vector type).
    unit_buf: rapier3d_f64::math::DVector,
    /// The finger bodies that may be welded into their hand body (see [`PhysicsParams::finger_sleep`]).
    sleepable: Option<(Vec<usize>, usize)>,
}

/// Damping of each multibody joint (N·m·s/rad): rapier's default for angular joints, kept under the servo.
const JOINT_DAMPING: f64 = 0.1;

/// Adds the normal force of collider pair `pair` (between owners `a` and `b`) to `contacts` when it touches.
fn add_pair(contacts: &mut Vec<ContactNow>, a: usize, b: usize, pair: &ContactPair, inv_dt: f64) {
    if !pair.has_any_active_contact() {
        return;
    }
    let force = pair.total_impulse_magnitude() * inv_dt;
    let key = (a.min(b), a.max(b));
    if let Some(last) = contacts.iter_mut().find(|c| (c.a, c.b) == key) {
        last.force_n += force;
    } else {
        contacts.push(ContactNow { a: key.0, b: key.1, force_n: force });
    }
}

/// The mimic finger's rigid coupling to the leader (multibody links `leader` and `follower`, each one DoF):
/// `q_follower = coeff * q_leader + offset`.
fn finger_coupling(leader: usize, follower: usize, coeff: f64, offset: f64) -> MultibodyDofCoupling {
    MultibodyDofCoupling {
        link1: leader,
        dof1: 0,
        axis1: 0,
        link2: follower,
        dof2: 0,
        axis2: 0,
        coeff,
        offset,
    }
}

/// Steps between reschedulings of the spring servo's gains (see [`PhysicsWorld::effective_inertia`]).
const SERVO_GAIN_PERIOD_STEPS: u64 = 8;

/// Index of a revolute joint's coordinate in rapier's multibody joint layout (linear x, y, z, then angular).
const REVOLUTE_COORD: usize = 3;

const G_ROBOT: Group = Group::GROUP_1;
const G_OBJECT: Group = Group::GROUP_2;
const G_STATIC: Group = Group::GROUP_3;

fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

/// An arm joint: revolute and not following another.
fn is_arm_joint(j: &super::robot::RobotJoint) -> bool {
    j.kind == MovingJointKind::Revolute && j.mimic.is_none()
}

/// Rotation taking the x axis onto `axis` (rapier's joints move along/about their frame's x).
fn x_to(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis)
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI))
}

impl PhysicsWorld {
    /// Builds the world. Errors name the robot body, joint or object at fault.
    pub fn new(spec: &WorldSpec, params: PhysicsParams) -> Result<Self, PhysicsError> {
        params.validate()?;
        let robot_err = |message: String| PhysicsError::Robot { robot: spec.robot.name.clone(), message };
        let mut rapier = RapierWorld::new();
        rapier.gravity = rapier3d_f64::math::Vector::new(0.0, 0.0, params.gravity_z);
        {
            let ip = &mut rapier.integration_parameters;
            ip.dt = params.dt;
            ip.num_solver_iterations = params.solver_iterations;
            // Several PGS sweeps per substep: a 30 g cap squeezed between a 9-DoF multibody's pads needs them to
            // converge (with one, the cap rolls out of the grasp).
            ip.num_internal_pgs_iterations = params.pgs_iterations;
            // Tolerances in metres: with length_unit = 1 the normalised values are absolute.
            ip.length_unit = 1.0;
            ip.normalized_allowed_linear_error = params.allowed_penetration_m;
            ip.normalized_prediction_distance = params.contact_prediction_m;
            ip.normalized_max_corrective_velocity = 0.2;
            ip.min_ccd_dt = params.dt / 100.0;
            // One Coulomb cone per contact point: the grasp depends on the friction at each pad contact.
            ip.friction_model = if params.coulomb_friction {
                rapier3d_f64::dynamics::FrictionModel::Coulomb
            } else {
                rapier3d_f64::dynamics::FrictionModel::Simplified
            };
            // Fresh manifolds every step: recycled ones keep stale anchors and let a grasp creep.
            ip.contact_recycling = params.contact_recycling;
            ip.contact_softness = SpringCoefficients::new(params.contact_hz, params.contact_damping_ratio);
            ip.static_contact_softness =
                SpringCoefficients::new(2.0 * params.contact_hz, params.contact_damping_ratio);
        }
        let mut owners: Vec<Owner> = Vec::new();

        // --- robot ---
        let bodies_spec = &spec.robot.bodies;
        if bodies_spec.is_empty() {
            return Err(robot_err("no bodies".into()));
        }
        let mut initial = vec![0.0; bodies_spec.len()];
        for (name, value) in &spec.initial_positions {
            let b = spec
                .robot
                .body_of_joint(name)
                .ok_or_else(|| PhysicsError::Unknown { kind: "joint", name: name.clone() })?;
            initial[b] = *value;
        }
        // Mimic joints follow their leader.
        for (b, body) in bodies_spec.iter().enumerate() {
            if let Some(j) = &body.joint {
                if let Some(m) = &j.mimic {
                    let l = spec
                        .robot
                        .body_of_joint(&m.leader)
                        .ok_or_else(|| PhysicsError::Unknown { kind: "joint", name: m.leader.clone() })?;
                    initial[b] = m.multiplier * initial[l] + m.offset;
                }
                initial[b] = initial[b].clamp(j.lower, j.upper);
            }
        }
        // Forward kinematics of the spec for the initial body poses.
        let mut t_world_body: Vec<Isometry3<f64>> = Vec::with_capacity(bodies_spec.len());
        for (b, body) in bodies_spec.iter().enumerate() {
            let t = match (body.parent, &body.joint) {
                (None, _) => spec.t_world_robot,
                (Some(p), Some(j)) => {
                    let motion = match j.kind {
                        MovingJointKind::Revolute => Isometry3::from_parts(
                            Default::default(),
                            UnitQuaternion::from_axis_angle(&j.axis, initial[b]),
                        ),
                        MovingJointKind::Prismatic => Isometry3::translation(
                            j.axis.x * initial[b],
                            j.axis.y * initial[b],
                            j.axis.z * initial[b],
                        ),
                    };
                    t_world_body[p] * j.t_parent_joint * motion
                }
                (Some(_), None) => {
                    return Err(robot_err(format!("body '{}' has a parent but no joint", body.name)))
                }
            };
            t_world_body.push(t);
        }
        let impulse_arm = params.robot_model != RobotModel::Multibody;
        let impulse_fingers = params.robot_model == RobotModel::ImpulseJoints;
        let mut robot_bodies = Vec::with_capacity(bodies_spec.len());
        let mut robot_joints = Vec::with_capacity(bodies_spec.len());
        let mut joint_frames = Vec::with_capacity(bodies_spec.len());
        let mut body_inertia = Vec::with_capacity(bodies_spec.len());
        for (b, body) in bodies_spec.iter().enumerate() {
            let builder =
                if body.parent.is_none() { RigidBodyBuilder::fixed() } else { RigidBodyBuilder::dynamic() };
            // Impulse joints have no joint-space armature: the rotor's reflected inertia goes to the link
            // about the joint axis (the same term in the joint's own equation; it also turns with the links
            // above, which a rotor geared to the joint would not).
            let mut inertia = body.inertia;
            if let Some(j) = body.joint.as_ref().filter(|j| impulse_arm && is_arm_joint(j)) {
                inertia += j.axis.into_inner() * j.axis.transpose() * params.arm_armature;
            }
            body_inertia.push(inertia);
            let mprops = MassProperties::with_inertia_matrix(
                vec_to_rapier(&body.com),
                body.mass,
                mat3_to_rapier(&inertia),
            );
            let gravity_scale = if params.gravity_compensation { 0.0 } else { 1.0 };
            let rb = builder
                .pose(iso_to_rapier(&t_world_body[b]))
                .additional_mass_properties(mprops)
                .gravity_scale(gravity_scale)
                .can_sleep(false)
                .build();
            let h = rapier.bodies.insert(rb);
            robot_bodies.push(h);
            // Colliders, one owner per URDF link.
            for (link, piece) in &body.collisions {
                let pad = spec.pad_links.iter().any(|p| p == link);
                let owner = match owners.iter().position(|o| o.name == *link) {
                    Some(i) => i,
                    None => {
                        owners.push(Owner { name: link.clone(), kind: OwnerKind::Robot { body: b, pad } });
                        owners.len() - 1
                    }
                };
                let Some((pose, shape)) = piece.to_rapier() else {
                    return Err(robot_err(format!("link '{link}': degenerate collision hull")));
                };
                let friction = if pad { params.pad_friction } else { params.robot_friction };
                let c = ColliderBuilder::new(shape)
                    .position(pose)
                    .density(0.0)
                    .friction(friction)
                    .restitution(0.0)
                    .collision_groups(groups(G_ROBOT, G_OBJECT | G_STATIC))
                    .user_data(owner as u128)
                    .build();
                rapier.colliders.insert_with_parent(c, h, &mut rapier.bodies);
            }
            let joint_handle = match (&body.joint, body.parent) {
                (Some(j), Some(p)) => {
                    let r = x_to(&j.axis);
                    let frame1 = j.t_parent_joint * r;
                    let frame2 = Isometry3::from_parts(Default::default(), r);
                    let (locked, axis) = match j.kind {
                        MovingJointKind::Revolute => (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX),
                        MovingJointKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX),
                    };
                    let mut gj = GenericJointBuilder::new(locked)
                        .local_frame1(iso_to_rapier(&frame1))
                        .local_frame2(iso_to_rapier(&frame2))
                        .contacts_enabled(false);
                    if j.lower.is_finite() && j.upper.is_finite() {
                        gj = gj.limits(axis, [j.lower, j.upper]);
                    }
                    joint_frames.push(Some((frame1, frame2)));
                    if if is_arm_joint(j) { impulse_arm } else { impulse_fingers } {
                        Some(JointRef::Impulse(rapier.impulse_joints.insert(
                            robot_bodies[p],
                            h,
                            gj.build(),
                            true,
                        )))
                    } else {
                        let handle = rapier
                            .multibody_joints
                            .insert(robot_bodies[p], h, gj.build(), true)
                            .ok_or_else(|| robot_err(format!("joint '{}' would close a loop", j.name)))?;
                        Some(JointRef::Multibody(handle))
                    }
                }
                _ => {
                    joint_frames.push(None);
                    None
                }
            };
            robot_joints.push(joint_handle);
        }
        // Classify the joints and set the initial coordinates, armature and the finger coupling.
        let mut arm_joints = Vec::new();
        let mut gripper: Option<GripperHandles> = None;
        for (b, body) in bodies_spec.iter().enumerate() {
            if let Some(j) = &body.joint {
                match (j.kind, &j.mimic) {
                    (MovingJointKind::Revolute, None) => arm_joints.push(b),
                    (MovingJointKind::Prismatic, None) if gripper.is_none() => {
                        gripper =
                            Some(GripperHandles { leader: b, follower: None, lower: j.lower, upper: j.upper })
                    }
                    (MovingJointKind::Prismatic, Some(_)) => {}
                    _ => return Err(robot_err(format!("joint '{}': unsupported joint arrangement", j.name))),
                }
            }
        }
        if let Some(g) = gripper.as_mut() {
            let leader_name =
                &bodies_spec[g.leader].joint.as_ref().map(|j| j.name.clone()).unwrap_or_default();
            g.follower = bodies_spec.iter().position(|b| {
                b.joint.as_ref().and_then(|j| j.mimic.as_ref()).is_some_and(|m| &m.leader == leader_name)
            });
        }
        let first_multibody = robot_joints.iter().flatten().find_map(|j| match j {
            JointRef::Multibody(h) => Some(*h),
            JointRef::Impulse(_) => None,
        });
        if let Some(first) = first_multibody {
            let (mb, _) =
                rapier.multibody_joints.get_mut(first).ok_or_else(|| robot_err("no multibody".into()))?;
            let mut disp = vec![0.0; mb.ndofs()];
            let link_of = |mbj: &rapier3d_f64::dynamics::MultibodyJointSet, h: RigidBodyHandle| {
                mbj.rigid_body_link(h).map(|l| l.id)
            };
            let ids: Vec<Option<usize>> =
                robot_bodies.iter().map(|h| link_of(&rapier.multibody_joints, *h)).collect();
            let (mb, _) =
                rapier.multibody_joints.get_mut(first).ok_or_else(|| robot_err("no multibody".into()))?;
            for b in 0..bodies_spec.len() {
                // Multibody joints only (under RobotModel::ImpulseArm the hand is the root of the fingers'
                // multibody and its own joint is an impulse joint).
                let (Some(JointRef::Multibody(_)), Some(id)) = (robot_joints[b], ids[b]) else { continue };
                let Some(link) = mb.link(id) else { continue };
                let a = link.assembly_id();
                disp[a] = initial[b];
                if arm_joints.contains(&b) {
                    mb.armature_mut()[a] = params.arm_armature;
                }
            }
            mb.apply_displacements(&disp);
            if let Some(g) = &gripper {
                if let (Some(f), Some(l1), Some(l2)) =
                    (g.follower, ids[g.leader], ids.get(g.follower.unwrap_or(0)).copied().flatten())
                {
                    let m = bodies_spec[f].joint.as_ref().and_then(|j| j.mimic.clone()).unwrap_or(
                        super::robot::MimicSpec { leader: String::new(), multiplier: 1.0, offset: 0.0 },
                    );
                    mb.add_dof_coupling(finger_coupling(l1, l2, m.multiplier, m.offset));
                }
            }
            // A free root (the hand under RobotModel::ImpulseArm) starts where its rigid body is.
            mb.forward_kinematics(&rapier.bodies, impulse_arm);
            mb.update_rigid_bodies(&mut rapier.bodies, false);
        }

        // --- objects ---
        let mut objects = Vec::with_capacity(spec.objects.len());
        for (i, o) in spec.objects.iter().enumerate() {
            o.validate()?;
            let owner = owners.len();
            owners.push(Owner { name: o.name.clone(), kind: OwnerKind::Object(i) });
            let builder = if o.is_static { RigidBodyBuilder::fixed() } else { RigidBodyBuilder::dynamic() };
            let can_sleep = params.sleeping && !o.is_static;
            let mut rb = builder.pose(iso_to_rapier(&o.t_world_object)).can_sleep(can_sleep).build();
            if can_sleep {
                let a = rb.activation_mut();
                a.normalized_linear_threshold = params.sleep_linear_mps;
                a.angular_threshold = params.sleep_angular_rps;
                a.time_until_sleep = params.sleep_after_s;
            }
            let h = rapier.bodies.insert(rb);
            let volume: f64 = o.pieces.iter().map(|p| p.volume()).sum();
            let density = if o.is_static || volume <= 0.0 { 0.0 } else { o.mass_kg / volume };
            let (member, filter) = if o.is_static {
                (G_STATIC, G_ROBOT | G_OBJECT)
            } else {
                (G_OBJECT, G_ROBOT | G_OBJECT | G_STATIC)
            };
            for p in &o.pieces {
                let (pose, shape) = p.to_rapier().ok_or_else(|| PhysicsError::Object {
                    object: o.name.clone(),
                    message: "degenerate convex piece".into(),
                })?;
                let c = ColliderBuilder::new(shape)
                    .position(pose)
                    .density(density)
                    .friction(o.friction)
                    .restitution(o.restitution)
                    .collision_groups(groups(member, filter))
                    .user_data(owner as u128)
                    .build();
                rapier.colliders.insert_with_parent(c, h, &mut rapier.bodies);
            }
            objects.push(ObjectEntry {
                name: o.name.clone(),
                class: o.class,
                is_static: o.is_static,
                body: h,
                t_world_object_initial: o.t_world_object,
            });
        }
        if spec.floor {
            let owner = owners.len();
            owners.push(Owner { name: "floor".into(), kind: OwnerKind::Floor });
            // A thick slab whose top face is the plane z = 0.
            let h = rapier.bodies.insert(
                RigidBodyBuilder::fixed()
                    .translation(rapier3d_f64::math::Vector::new(0.0, 0.0, -0.5))
                    .build(),
            );
            let c = ColliderBuilder::cuboid(20.0, 20.0, 0.5)
                .friction(params.floor_friction)
                .collision_groups(groups(G_STATIC, G_ROBOT | G_OBJECT))
                .user_data(owner as u128)
                .build();
            rapier.colliders.insert_with_parent(c, h, &mut rapier.bodies);
        }

        let mut subtree: Vec<Vec<usize>> = (0..bodies_spec.len()).map(|b| vec![b]).collect();
        for b in (0..bodies_spec.len()).rev() {
            if let Some(p) = bodies_spec[b].parent {
                let below = subtree[b].clone();
                subtree[p].extend(below);
            }
        }
        let hold_q = arm_joints.iter().map(|&b| initial[b]).collect();
        let gripper_default = match &gripper {
            Some(g) if initial[g.leader] < 0.5 * (g.lower + g.upper) => GripperAction::Close,
            _ => GripperAction::Open,
        };
        let mut world = Self {
            rapier,
            params,
            robot: spec.robot.clone(),
            robot_bodies,
            robot_joints,
            joint_frames,
            subtree,
            body_inertia,
            arm_joints,
            gripper,
            objects,
            owners,
            ctrl: ControllerState {
                plan: None,
                plan_to_arm: Vec::new(),
                hold_q,
                gripper_default,
                servo_inertia: Vec::new(),
                finger_sleep: Default::default(),
            },
            time_s: 0.0,
            steps: 0,
            pair_stats: BTreeMap::new(),
            contacts_now: Vec::new(),
            contacts_stale: true,
            owner_awake: Vec::new(),
            owner_collider_handles: Vec::new(),
            q_buf: Vec::new(),
            qd_buf: Vec::new(),
            servo_torques: false,
            unit_buf: rapier3d_f64::math::DVector::zeros(0),
            sleepable: None,
        };
        world.sleepable = world.find_sleepable_fingers();
        world.owner_collider_handles = (0..world.owners.len()).map(|o| world.owner_colliders(o)).collect();
        world.apply_controls();
        world.update_limit_set();
        Ok(world)
    }

    /// The parameters in use.
    pub fn params(&self) -> &PhysicsParams {
        &self.params
    }

    /// Simulated time since construction (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The robot description the world was built from.
    pub fn robot(&self) -> &RobotSpec {
        &self.robot
    }

    /// Names of the arm joints the controller tracks (revolute, not mimic), in spec order.
    pub fn arm_joint_names(&self) -> Vec<String> {
        self.arm_joints
            .iter()
            .filter_map(|&b| self.robot.bodies[b].joint.as_ref().map(|j| j.name.clone()))
            .collect()
    }

    /// Collider owners (robot links, objects, floor); contact reports index into this.
    pub fn owners(&self) -> &[Owner] {
        &self.owners
    }

    /// The objects.
    pub fn objects(&self) -> &[ObjectEntry] {
        &self.objects
    }

    /// Index of the owner with this name.
    pub fn owner_index(&self, name: &str) -> Option<usize> {
        self.owners.iter().position(|o| o.name == name)
    }

    /// Installs a plan; its time 0 is now. Joint names must be arm joints of the world.
    pub fn set_plan(&mut self, plan: ControlPlan) -> Result<(), PhysicsError> {
        plan.validate()?;
        let names = self.arm_joint_names();
        let mut map = Vec::with_capacity(plan.arm.joint_names.len());
        for n in &plan.arm.joint_names {
            map.push(
                names
                    .iter()
                    .position(|a| a == n)
                    .ok_or_else(|| PhysicsError::Unknown { kind: "joint", name: n.clone() })?,
            );
        }
        // The gripper keeps its last command, and joints the new plan does not name keep their last targets.
        if let Some(old) = &self.ctrl.plan {
            if let Some(g) = old.gripper_at(self.time_s) {
                self.ctrl.gripper_default = g;
            }
            old.arm.sample(self.time_s, &mut self.q_buf, &mut self.qd_buf);
            for (i, &a) in self.ctrl.plan_to_arm.iter().enumerate() {
                self.ctrl.hold_q[a] = self.q_buf[i];
            }
        }
        let mut shifted = plan;
        for k in &mut shifted.arm.knots {
            k.time_s += self.time_s;
        }
        for e in &mut shifted.gripper {
            e.time_s += self.time_s;
        }
        self.ctrl.plan = Some(shifted);
        self.ctrl.plan_to_arm = map;
        Ok(())
    }

    /// End time of the installed plan in world time (s); the current time without a plan.
    pub fn plan_end_s(&self) -> f64 {
        self.ctrl.plan.as_ref().map_or(self.time_s, |p| p.end_time())
    }

    /// The gripper command at the current time: the plan's last event so far, else the held command.
    fn gripper_command(&self) -> GripperAction {
        self.ctrl.plan.as_ref().and_then(|p| p.gripper_at(self.time_s)).unwrap_or(self.ctrl.gripper_default)
    }

    /// Sets the servo targets for the current time.
    fn apply_controls(&mut self) {
        // The controller samples the plan at this tick, whichever servo runs (sampling the spring's targets
        // at t + dt, where its implicit step compares them, tracked the flange 0.62 mm instead of 0.71 mm but
        // let the funnel move 0.51 mm in the hand instead of 0.38 mm over `dsr trial --task both -n 20`).
        let t = self.time_s;
        let n_arm = self.arm_joints.len();
        // Arm targets: held values, overwritten by the plan's joints.
        let mut q_t = self.ctrl.hold_q.clone();
        let mut qd_t = vec![0.0; n_arm];
        let grip = self.gripper_command();
        if let Some(plan) = &self.ctrl.plan {
            plan.arm.sample(t, &mut self.q_buf, &mut self.qd_buf);
            for (i, &a) in self.ctrl.plan_to_arm.iter().enumerate() {
                q_t[a] = self.q_buf[i];
                qd_t[a] = self.qd_buf[i];
            }
        }
        let w = 2.0 * std::f64::consts::PI * self.params.arm_servo_hz;
        let (k, c) = (w * w, 2.0 * self.params.arm_damping_ratio * w);
        let is_impulse = |j: Option<JointRef>| matches!(j, Some(JointRef::Impulse(_)));
        if self.servo_torques {
            // Saturated servos' explicit torques of the last step.
            for &h in &self.robot_bodies {
                self.rapier.bodies[h].reset_torques(false);
            }
            self.servo_torques = false;
        }
        let spring = self.params.arm_servo == ArmServo::ImplicitSpring;
        if spring {
            self.ctrl.servo_inertia.resize(self.robot.bodies.len(), 0.0);
        }
        for i in 0..self.arm_joints.len() {
            let b = self.arm_joints[i];
            let effort = self.robot.bodies[b].joint.as_ref().map_or(0.0, |j| j.effort);
            if spring && !is_impulse(self.robot_joints[b]) {
                // The gains are rescheduled every few steps (the inertia changes with the pose, slowly next to
                // the servo's 80 Hz): each rescheduling costs one solve with the factored matrix per joint.
                let due =
                    self.steps.is_multiple_of(SERVO_GAIN_PERIOD_STEPS) || self.ctrl.servo_inertia[b] <= 0.0;
                if due {
                    // Before the first step there is no factored matrix yet: the axis inertia instead (after
                    // the fingers are welded or rebuilt, until the next step factors one: the last gains).
                    let last = self.ctrl.servo_inertia[b];
                    self.ctrl.servo_inertia[b] = match self.effective_inertia(b) {
                        Some(m) => m,
                        None if last > 0.0 => last,
                        None => self.axis_inertia(b) + self.params.arm_armature,
                    };
                }
                let inertia = self.ctrl.servo_inertia[b];
                self.set_spring_servo(b, q_t[i], qd_t[i], k * inertia, c * inertia, effort);
                continue;
            }
            // The multibody's acceleration-based motor scales the gains by the joint's inertia from the
            // mass matrix; an impulse joint's would use the two adjacent links only, so the gains are scaled
            // here by the inertia about the axis of everything below the joint.
            let (model, stiffness, damping) = if is_impulse(self.robot_joints[b]) {
                let m = self.axis_inertia(b);
                (MotorModel::ForceBased, k * m, c * m)
            } else {
                (MotorModel::AccelerationBased, k, c)
            };
            if let Some(d) = self.joint_data_mut(b) {
                d.set_motor_model(JointAxis::AngX, model);
                d.set_motor(JointAxis::AngX, q_t[i], qd_t[i], stiffness, damping);
                d.set_motor_max_force(JointAxis::AngX, effort);
            }
        }
        let Some(g) = self.gripper.clone() else { return };
        // Velocity servo towards the stop, saturating at the grip force.
        let v = match grip {
            GripperAction::Open => self.params.finger_speed_mps,
            GripperAction::Close => -self.params.finger_speed_mps,
        };
        let f = self.params.grip_force_n;
        let mimic = g.follower.and_then(|b| {
            self.robot.bodies[b].joint.as_ref().and_then(|j| j.mimic.as_ref()).map(|m| (b, m.clone()))
        });
        match mimic {
            Some((follower, m)) if is_impulse(self.robot_joints[g.leader]) && m.multiplier != 0.0 => {
                // Each finger servoed to where the mean of the two (in the leader's coordinate) will be
                // after this step at the commanded speed: free fingers close together at that speed; a
                // stalled finger holds the other back (0.1 mm), as the linkage would; each finger's force
                // stays within the grip force.
                let (Some((ql, _)), Some((qf, _))) = (self.joint_state(g.leader), self.joint_state(follower))
                else {
                    return;
                };
                let target = 0.5 * (ql + (qf - m.offset) / m.multiplier) + v * self.params.dt;
                let (kf, df) = (self.params.finger_sync_stiffness, FINGER_SYNC_DAMPING);
                for (b, pos, vel) in
                    [(g.leader, target, v), (follower, m.multiplier * target + m.offset, m.multiplier * v)]
                {
                    if let Some(d) = self.joint_data_mut(b) {
                        d.set_motor_model(JointAxis::LinX, MotorModel::ForceBased);
                        d.set_motor(JointAxis::LinX, pos, vel, kf, df);
                        d.set_motor_max_force(JointAxis::LinX, f);
                    }
                }
            }
            _ => {
                // The mimic coupling shares the actuator's force between the two fingers, so the actuator
                // gives twice the pad force.
                let max_force = if g.follower.is_some() { 2.0 } else { 1.0 } * f;
                if let Some(d) = self.joint_data_mut(g.leader) {
                    d.set_motor_model(JointAxis::LinX, MotorModel::ForceBased);
                    d.set_motor_velocity(JointAxis::LinX, v, 1.0e5);
                    d.set_motor_max_force(JointAxis::LinX, max_force);
                }
            }
        }
    }

    /// [`ArmServo::ImplicitSpring`] for multibody arm joint `b`: a joint spring with rest at the target
    /// (shifted by `damping / stiffness x target speed`, so that the implicit damper pulls towards the target
    /// speed rather than to rest) and a joint damper, stiffness `ks` (N·m/rad) and damping `ds` (N·m·s/rad);
    /// or, when that servo would now need more than `effort`, no spring and the effort limit as an explicit
    /// joint torque.
    fn set_spring_servo(&mut self, b: usize, q_target: f64, qd_target: f64, ks: f64, ds: f64, effort: f64) {
        let Some(JointRef::Multibody(h)) = self.robot_joints[b] else { return };
        let Some((q, qd)) = self.joint_state(b) else { return };
        let tau = -ks * (q + qd * self.params.dt - q_target) - ds * (qd - qd_target);
        let saturated = tau.abs() > effort;
        let Some((mb, id)) = self.rapier.multibody_joints.get_mut(h) else { return };
        let Some(link) = mb.link_mut(id) else { return };
        let a = link.assembly_id();
        if saturated {
            link.joint.set_spring(REVOLUTE_COORD, 0.0, 0.0);
            mb.damping_mut()[a] = JOINT_DAMPING;
        } else {
            link.joint.set_spring(REVOLUTE_COORD, ks, q_target + ds / ks * qd_target);
            mb.damping_mut()[a] = JOINT_DAMPING + ds;
            return;
        }
        // Saturated: the limit torque about the joint axis, on the body and back on its parent.
        let (Some(p), Some((f1, _))) = (self.robot.bodies[b].parent, self.joint_frames[b]) else { return };
        let axis = iso_from_rapier(self.rapier.bodies[self.robot_bodies[p]].position()).rotation
            * (f1.rotation * Vector3::x());
        let torque = axis * effort.copysign(tau);
        self.rapier.bodies[self.robot_bodies[b]].add_torque(vec_to_rapier(&torque), false);
        self.rapier.bodies[self.robot_bodies[p]].add_torque(vec_to_rapier(&-torque), false);
        self.servo_torques = true;
    }

    /// The rapier data of body `b`'s joint (multibody link joint or impulse joint).
    fn joint_data_mut(&mut self, b: usize) -> Option<&mut GenericJoint> {
        match self.robot_joints.get(b).copied().flatten()? {
            JointRef::Multibody(h) => {
                let (mb, id) = self.rapier.multibody_joints.get_mut(h)?;
                mb.link_mut(id).map(|l| &mut l.joint.data)
            }
            JointRef::Impulse(h) => self.rapier.impulse_joints.get_mut(h, false).map(|j| &mut j.data),
        }
    }

    /// Position (rad or m) and speed (rad/s or m/s) of body `b`'s joint. Impulse joints: measured between
    /// the joint frames on the parent and on the body, as rapier's motors and limits measure it.
    fn joint_state(&self, b: usize) -> Option<(f64, f64)> {
        let kind = self.robot.bodies[b].joint.as_ref()?.kind;
        if let Some(q) = self.ctrl.finger_sleep.welded_travel(b) {
            return Some((q, 0.0));
        }
        match self.robot_joints.get(b).copied().flatten()? {
            JointRef::Multibody(h) => {
                let (mb, id) = self.rapier.multibody_joints.get(h)?;
                let link = mb.link(id)?;
                let coord = match kind {
                    MovingJointKind::Revolute => REVOLUTE_COORD,
                    MovingJointKind::Prismatic => 0,
                };
                let q = link.joint().coords()[coord];
                let qd = mb.joint_velocity(link).iter().next().copied().unwrap_or(0.0);
                Some((q, qd))
            }
            JointRef::Impulse(_) => {
                let p = self.robot.bodies[b].parent?;
                let (f1, f2) = self.joint_frames[b]?;
                let rb1 = &self.rapier.bodies[self.robot_bodies[p]];
                let rb2 = &self.rapier.bodies[self.robot_bodies[b]];
                let w1 = iso_from_rapier(rb1.position()) * f1;
                let w2 = iso_from_rapier(rb2.position()) * f2;
                let rel = w1.inverse() * w2;
                let axis = w1.rotation * Vector3::x();
                match kind {
                    MovingJointKind::Revolute => {
                        let r = rel.rotation.quaternion();
                        let (x, w) = if r.w < 0.0 { (-r.i, -r.w) } else { (r.i, r.w) };
                        let qd = (vec_from_rapier(rb2.angvel()) - vec_from_rapier(rb1.angvel())).dot(&axis);
                        Some((2.0 * x.atan2(w), qd))
                    }
                    MovingJointKind::Prismatic => {
                        let at = super::convert::point_to_rapier(&Point3::from(w2.translation.vector));
                        let v = vec_from_rapier(rb2.velocity_at_point(at))
                            - vec_from_rapier(rb1.velocity_at_point(at));
                        Some((rel.translation.vector.x, v.dot(&axis)))
                    }
                }
            }
        }
    }

    /// Inertia about body `b`'s joint axis of everything at or below it with the joints below held (kg·m²):
    /// the joint's diagonal entry of the joint-space mass matrix, armature included under
    /// [`RobotModel::ImpulseJoints`].
    fn axis_inertia(&self, b: usize) -> f64 {
        let (Some(p), Some((f1, _))) = (self.robot.bodies[b].parent, self.joint_frames[b]) else {
            return 0.0;
        };
        let w1 = iso_from_rapier(self.rapier.bodies[self.robot_bodies[p]].position()) * f1;
        let u = w1.rotation * Vector3::x();
        let o = Point3::from(w1.translation.vector);
        let mut m = 0.0;
        for &d in &self.subtree[b] {
            let body = &self.robot.bodies[d];
            let t = iso_from_rapier(self.rapier.bodies[self.robot_bodies[d]].position());
            let r = t * Point3::from(body.com) - o;
            let u_body = t.rotation.inverse() * u;
            m += body.mass * u.cross(&r).norm_squared() + u_body.dot(&(self.body_inertia[d] * u_body));
        }
        m
    }

    /// The inertia multibody joint `b` presents to its servo (kg·m²): `1 / (A⁻¹)ᵢᵢ` of the joint-space matrix
    /// `A` the last step factored (mass matrix, armature, and every joint's implicit servo terms), less this
    /// joint's own servo terms: the joint's inertia with the other joints under their servos for one step,
    /// the scaling rapier's acceleration-based motors use (there with no servo terms in `A`). `None` before
    /// the first step.
    fn effective_inertia(&mut self, b: usize) -> Option<f64> {
        let Some(JointRef::Multibody(h)) = self.robot_joints[b] else { return None };
        let (mb, id) = self.rapier.multibody_joints.get(h)?;
        let link = mb.link(id)?;
        let a = link.assembly_id();
        let lu = mb.inv_augmented_mass();
        let n = mb.ndofs();
        if lu.l().nrows() != n {
            return None;
        }
        let e = &mut self.unit_buf;
        e.resize_vertically_mut(n, 0.0);
        e.fill(0.0);
        e[a] = 1.0;
        if !lu.solve_mut(e) || e[a].is_nan() || e[a] <= 0.0 {
            return None;
        }
        let dt = self.params.dt;
        let (k, _) = link.joint().spring(REVOLUTE_COORD);
        let m = 1.0 / e[a] - dt * mb.damping()[a] - dt * dt * k;
        (m > 0.0).then_some(m)
    }

    /// Puts each limited joint's limit in the solver only while the joint is near it (see
    /// [`PhysicsParams::limits_near_only`]); with the option off, every limit stays in.
    fn update_limit_set(&mut self) {
        let dt = self.params.dt;
        for b in 0..self.robot.bodies.len() {
            let Some(j) = &self.robot.bodies[b].joint else { continue };
            if !(j.lower.is_finite() && j.upper.is_finite()) {
                continue;
            }
            let (lower, upper) = (j.lower, j.upper);
            let (axis, margin) = match j.kind {
                MovingJointKind::Revolute => (JointAxis::AngX, LIMIT_MARGIN_RAD),
                MovingJointKind::Prismatic => (JointAxis::LinX, LIMIT_MARGIN_M),
            };
            let near = match self.joint_state(b) {
                Some((q, qd)) if self.params.limits_near_only => {
                    let reach = margin + LIMIT_LOOKAHEAD_STEPS * qd.abs() * dt;
                    // A NaN coordinate keeps the limit in.
                    !(q - lower >= reach && upper - q >= reach)
                }
                _ => true,
            };
            if let Some(d) = self.joint_data_mut(b) {
                if near {
                    d.limit_axes.insert(axis.into());
                } else {
                    d.limit_axes.remove(axis.into());
                }
            }
        }
    }

    /// Advances one step (dt) under the controller.
    pub fn step(&mut self) {
        self.wake_fingers_if_needed();
        self.apply_controls();
        self.update_limit_set();
        self.rapier.step();
        self.time_s += self.params.dt;
        self.steps += 1;
        self.record_contacts();
        self.update_finger_sleep();
    }

    /// Steps until `duration_s` more seconds have passed (rounded to whole steps).
    pub fn run_for(&mut self, duration_s: f64) {
        let n = (duration_s / self.params.dt).round().max(0.0) as u64;
        for _ in 0..n {
            self.step();
        }
    }

    /// Steps until the plan is over, then `settle_s` more.
    pub fn run_plan(&mut self, settle_s: f64) {
        let end = self.plan_end_s() + settle_s;
        while self.time_s + 0.5 * self.params.dt < end {
            self.step();
        }
    }

    fn record_contacts(&mut self) {
        // Pairs between owners that are both asleep or fixed were not touched by this step's solver, so their
        // forces are last step's: they are carried over instead of summed again (the resting engine alone has
        // ~80 collider pairs with the table and its cap). After a restore every pair is summed once.
        self.owner_awake.clear();
        for o in &self.owners {
            let awake = match o.kind {
                OwnerKind::Floor => false,
                OwnerKind::Robot { .. } => true,
                OwnerKind::Object(i) => {
                    let e = &self.objects[i];
                    !e.is_static && !self.rapier.bodies[e.body].is_sleeping()
                }
            };
            self.owner_awake.push(awake);
        }
        let full_scan = std::mem::take(&mut self.contacts_stale);
        if full_scan {
            self.contacts_now = self.summed_contacts();
        } else {
            let previous = std::mem::take(&mut self.contacts_now);
            let inv_dt = 1.0 / self.params.dt;
            let owner_of = |h: ColliderHandle| self.rapier.colliders.get(h).map(|c| c.user_data as usize);
            // Only the pairs of awake owners' colliders; a pair of two awake owners once, from the first.
            for (a, colliders) in self.owner_collider_handles.iter().enumerate() {
                if !self.owner_awake[a] {
                    continue;
                }
                for &h in colliders {
                    for pair in self.rapier.narrow_phase.contact_pairs_with(h) {
                        let other = if pair.collider1 == h { pair.collider2 } else { pair.collider1 };
                        let Some(b) = owner_of(other) else { continue };
                        if b < a && self.owner_awake.get(b).copied().unwrap_or(false) {
                            continue;
                        }
                        add_pair(&mut self.contacts_now, a, b, pair, inv_dt);
                    }
                }
            }
            for c in previous {
                let resting = !self.owner_awake.get(c.a).copied().unwrap_or(true)
                    && !self.owner_awake.get(c.b).copied().unwrap_or(true);
                if resting {
                    self.contacts_now.push(c);
                }
            }
        }
        let t = self.time_s;
        for c in &self.contacts_now {
            let s = self.pair_stats.entry((c.a, c.b)).or_insert(PairStats {
                peak_force_n: 0.0,
                first_s: t,
                last_s: t,
            });
            s.peak_force_n = s.peak_force_n.max(c.force_n);
            s.last_s = t;
        }
    }

    /// The contacts of the last step summed afresh over every collider pair (what [`Self::contacts_now`]
    /// holds, where resting pairs are carried over from the step they were last solved in).
    pub fn summed_contacts(&self) -> Vec<ContactNow> {
        let inv_dt = 1.0 / self.params.dt;
        let mut out = Vec::new();
        for (a, b, pair) in self.owner_pairs() {
            add_pair(&mut out, a, b, pair, inv_dt);
        }
        out
    }

    /// Every collider pair of the narrow phase with the owners of its two colliders.
    fn owner_pairs(&self) -> impl Iterator<Item = (usize, usize, &ContactPair)> + '_ {
        self.rapier.narrow_phase.contact_pairs().filter_map(|pair| {
            let c1 = self.rapier.colliders.get(pair.collider1)?;
            let c2 = self.rapier.colliders.get(pair.collider2)?;
            Some((c1.user_data as usize, c2.user_data as usize, pair))
        })
    }

    /// Contact points between two owners in the last step: (world normal, normal impulse, tangent impulse
    /// magnitude, distance), for diagnostics.
    pub fn contact_points(&self, a: usize, b: usize) -> Vec<(Vector3<f64>, f64, f64, f64)> {
        let mut out = Vec::new();
        for (x, y, pair) in self.owner_pairs() {
            if (x, y) != (a, b) && (x, y) != (b, a) {
                continue;
            }
            let Some(rigid) = pair.rigid() else { continue };
            for m in &rigid.manifolds {
                for p in &m.points {
                    let t = p.data.tangent_impulse;
                    let tn = (t[0] * t[0] + t[1] * t[1]).sqrt();
                    out.push((vec_from_rapier(m.data.normal), p.data.impulse, tn, p.dist));
                }
            }
        }
        out
    }

    /// Contacts of the last step, between owners.
    pub fn contacts_now(&self) -> &[ContactNow] {
        &self.contacts_now
    }

    /// Force between two owners in the last step (N); 0 when not touching.
    pub fn contact_force_now(&self, a: usize, b: usize) -> f64 {
        let key = (a.min(b), a.max(b));
        self.contacts_now.iter().find(|c| (c.a, c.b) == key).map_or(0.0, |c| c.force_n)
    }

    /// Contact statistics per owner pair (indices into [`Self::owners`], smaller first) since construction.
    pub fn pair_stats(&self) -> &BTreeMap<(usize, usize), PairStats> {
        &self.pair_stats
    }

    /// Forgets the contact statistics (e.g. after settling, before a trial starts).
    pub fn reset_pair_stats(&mut self) {
        self.pair_stats.clear();
    }

    fn object(&self, name: &str) -> Result<&ObjectEntry, PhysicsError> {
        self.objects
            .iter()
            .find(|o| o.name == name)
            .ok_or_else(|| PhysicsError::Unknown { kind: "object", name: name.to_string() })
    }

    /// Current pose of an object (`T_world_object`).
    pub fn object_pose(&self, name: &str) -> Result<Isometry3<f64>, PhysicsError> {
        let o = self.object(name)?;
        Ok(iso_from_rapier(self.rapier.bodies[o.body].position()))
    }

    /// Current linear velocity of an object's frame origin... of its centre of mass (m/s, world).
    pub fn object_velocity(&self, name: &str) -> Result<Vector3<f64>, PhysicsError> {
        let o = self.object(name)?;
        Ok(vec_from_rapier(self.rapier.bodies[o.body].linvel()))
    }

    /// Moves an object (and zeroes its velocity); for tests and scene resets.
    pub fn set_object_pose(
        &mut self,
        name: &str,
        t_world_object: &Isometry3<f64>,
    ) -> Result<(), PhysicsError> {
        let h = self.object(name)?.body;
        let rb = &mut self.rapier.bodies[h];
        rb.set_position(iso_to_rapier(t_world_object), true);
        rb.set_linvel(rapier3d_f64::math::Vector::ZERO, true);
        rb.set_angvel(rapier3d_f64::math::Vector::ZERO, true);
        Ok(())
    }

    /// Sets a constant external force (N, world) on an object, applied at `p_world` (m), until changed; a zero
    /// force clears it. For push tests (does the engine slide when pushed hard?).
    pub fn set_object_force(
        &mut self,
        name: &str,
        force_world: &Vector3<f64>,
        p_world: &nalgebra::Point3<f64>,
    ) -> Result<(), PhysicsError> {
        let h = self.object(name)?.body;
        let rb = &mut self.rapier.bodies[h];
        rb.reset_forces(true);
        rb.add_force_at_point(vec_to_rapier(force_world), super::convert::point_to_rapier(p_world), true);
        Ok(())
    }

    /// Current world pose of a URDF link of the robot (`T_world_link`).
    pub fn link_pose(&self, link: &str) -> Result<Isometry3<f64>, PhysicsError> {
        let (b, t_body_link) = self
            .robot
            .body_of_link(link)
            .ok_or_else(|| PhysicsError::Unknown { kind: "link", name: link.to_string() })?;
        Ok(iso_from_rapier(self.rapier.bodies[self.robot_bodies[b]].position()) * t_body_link)
    }

    /// Current position of a moving joint (rad or m).
    pub fn joint_position(&self, joint: &str) -> Result<f64, PhysicsError> {
        let unknown = || PhysicsError::Unknown { kind: "joint", name: joint.to_string() };
        let b = self.robot.body_of_joint(joint).ok_or_else(unknown)?;
        self.joint_state(b).map(|(q, _)| q).ok_or_else(unknown)
    }

    /// Positions of the arm joints, in [`Self::arm_joint_names`] order (rad).
    pub fn arm_positions(&self) -> Vec<f64> {
        self.arm_joint_names().iter().map(|n| self.joint_position(n).unwrap_or(f64::NAN)).collect()
    }

    /// Opening between the pads (m): the sum of both fingers' travel (each finger's travel twice without a
    /// mimic finger).
    pub fn gripper_opening_m(&self) -> Option<f64> {
        let g = self.gripper.as_ref()?;
        let name = |b: usize| self.robot.bodies[b].joint.as_ref().map(|j| j.name.clone());
        let a = self.joint_position(&name(g.leader)?).ok()?;
        let b = match g.follower {
            Some(f) => self.joint_position(&name(f)?).ok()?,
            None => a,
        };
        Some(a + b)
    }

    /// Saves the whole dynamic state (bodies, joints, contacts with their warm-start impulses, controller).
    pub fn snapshot(&self) -> WorldSnapshot {
        WorldSnapshot {
            bodies: self.rapier.bodies.clone(),
            colliders: self.rapier.colliders.clone(),
            impulse_joints: self.rapier.impulse_joints.clone(),
            multibody_joints: self.rapier.multibody_joints.clone(),
            islands: self.rapier.islands.clone(),
            broad_phase: self.rapier.broad_phase.clone(),
            narrow_phase: self.rapier.narrow_phase.clone(),
            time_s: self.time_s,
            steps: self.steps,
            ctrl: self.ctrl.clone(),
            pair_stats: self.pair_stats.clone(),
        }
    }

    /// Restores a snapshot taken from this world (or one built from the same spec).
    pub fn restore(&mut self, s: &WorldSnapshot) {
        self.rapier.bodies = s.bodies.clone();
        self.rapier.colliders = s.colliders.clone();
        self.rapier.impulse_joints = s.impulse_joints.clone();
        self.rapier.multibody_joints = s.multibody_joints.clone();
        self.rapier.islands = s.islands.clone();
        self.rapier.broad_phase = s.broad_phase.clone();
        self.rapier.narrow_phase = s.narrow_phase.clone();
        self.time_s = s.time_s;
        self.steps = s.steps;
        self.ctrl = s.ctrl.clone();
        self.pair_stats = s.pair_stats.clone();
        self.contacts_now.clear();
        self.contacts_stale = true;
    }

    /// Every body's pose and velocity as raw bits, for bitwise comparisons of runs.
    pub fn state_bits(&self) -> Vec<u64> {
        let mut out = Vec::new();
        let mut handles: Vec<RigidBodyHandle> = self.rapier.bodies.iter().map(|(h, _)| h).collect();
        handles.sort_by_key(|h| h.into_raw_parts());
        for h in handles {
            let rb = &self.rapier.bodies[h];
            let p = rb.position();
            let (v, w) = (rb.linvel(), rb.angvel());
            for x in [
                p.translation.x,
                p.translation.y,
                p.translation.z,
                p.rotation.x,
                p.rotation.y,
                p.rotation.z,
                p.rotation.w,
                v.x,
                v.y,
                v.z,
                w.x,
                w.y,
                w.z,
            ] {
                out.push(x.to_bits());
            }
        }
        out
    }

    /// The rapier collider handles of an owner (for custom queries).
    pub fn owner_colliders(&self, owner: usize) -> Vec<ColliderHandle> {
        self.rapier.colliders.iter().filter(|(_, c)| c.user_data as usize == owner).map(|(h, _)| h).collect()
    }

    /// Signed distance between the colliders of owners `a` and `b` in their current poses (m): the smallest
    /// gap between any piece of one and any piece of the other, negative by the deepest penetration when they
    /// overlap. `None` when either owner has no collider or every pair is farther apart than `max_m`.
    pub fn owner_distance(&self, a: usize, b: usize, max_m: f64) -> Option<f64> {
        let (ca, cb) = (self.owner_colliders(a), self.owner_colliders(b));
        let mut best: Option<f64> = None;
        for ha in &ca {
            let c1 = &self.rapier.colliders[*ha];
            for hb in &cb {
                let c2 = &self.rapier.colliders[*hb];
                let hit = rapier3d_f64::parry::query::contact(
                    c1.position(),
                    c1.shape(),
                    c2.position(),
                    c2.shape(),
                    max_m,
                );
                if let Ok(Some(contact)) = hit {
                    best = Some(best.map_or(contact.dist, |d| d.min(contact.dist)));
                }
            }
        }
        best
    }

    /// Number of dynamic objects not asleep.
    pub fn awake_objects(&self) -> usize {
        self.objects.iter().filter(|o| !o.is_static && !self.rapier.bodies[o.body].is_sleeping()).count()
    }

    /// Total mass of an object's body (kg).
    pub fn object_mass(&self, name: &str) -> Result<f64, PhysicsError> {
        let o = self.object(name)?;
        Ok(self.rapier.bodies[o.body].mass())
    }

    /// Are the gripper's fingers welded into the hand right now (see [`PhysicsParams::finger_sleep`])?
    pub fn fingers_asleep(&self) -> bool {
        self.ctrl.finger_sleep.asleep()
    }

    /// Is this robot body a finger (role `Finger`)?
    pub fn is_finger_body(&self, body: usize) -> bool {
        self.robot.bodies.get(body).is_some_and(|b| b.role == BodyRole::Finger)
    }

    /// Orientation helper: the rotation of an object's pose as a nalgebra quaternion.
    pub fn object_rotation(&self, name: &str) -> Result<UnitQuaternion<f64>, PhysicsError> {
        Ok(self.object_pose(name)?.rotation)
    }
}
