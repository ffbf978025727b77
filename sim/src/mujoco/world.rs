//! The MuJoCo world: the MJCF of a [`WorldSpec`] compiled by libmujoco, stepped at the rapier world's rate
//! under the same controller (joint PD with gains per unit joint inertia and exact gravity compensation, a
//! velocity-servoed force-limited gripper), tracking the same [`ControlPlan`].

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use mujoco_rs::prelude::{MjData, MjModel, MjtObjBase};

use super::error::MujocoError;
use super::mjcf::{build_mjcf, Mjcf};
use crate::physics::plan::{ControlPlan, GripperAction};
use crate::physics::robot::RobotSpec;
use crate::physics::world::{ContactNow, Owner};
use crate::physics::{PhysicsError, PhysicsParams, WorldSpec};
use crate::scoring::ScoredWorld;

/// Controller state: what the arm holds without a plan and the installed plan (times in world time).
#[derive(Clone, Debug)]
struct Controller {
    plan: Option<ControlPlan>,
    /// For each plan joint, the index into the arm joints.
    plan_to_arm: Vec<usize>,
    hold_q: Vec<f64>,
    gripper_default: GripperAction,
}

/// Addresses of one joint in MuJoCo's state vectors.
#[derive(Clone, Copy, Debug)]
struct JointAddr {
    qpos: usize,
    dof: usize,
}

/// One trial's physics world in MuJoCo.
pub struct MujocoWorld {
    data: MjData<Box<MjModel>>,
    mjcf: Mjcf,
    params: PhysicsParams,
    robot: RobotSpec,
    /// Owner of each MuJoCo geom (by geom id).
    geom_owner: Vec<usize>,
    /// MuJoCo body id of each robot body (spec order) and of each object.
    robot_body_ids: Vec<usize>,
    object_body_ids: Vec<usize>,
    object_names: Vec<String>,
    arm: Vec<JointAddr>,
    gripper: Option<JointAddr>,
    ctrl: Controller,
    steps: u64,
    contacts_now: Vec<ContactNow>,
    full_m: Vec<f64>,
    q_buf: Vec<f64>,
    qd_buf: Vec<f64>,
}

fn unknown(kind: &'static str, name: &str) -> PhysicsError {
    PhysicsError::Unknown { kind, name: name.to_string() }
}

impl MujocoWorld {
    /// Builds the MJCF of `spec`, compiles it and places the robot at its initial joint positions. Errors name
    /// the body, joint or object at fault, or carry MuJoCo's compiler message.
    pub fn new(spec: &WorldSpec, params: PhysicsParams) -> Result<Self, MujocoError> {
        let mjcf = build_mjcf(spec, &params)?;
        let model = MjModel::from_xml_string(&mjcf.xml)
            .map_err(|e| MujocoError::Compile(with_line(&e.to_string(), &mjcf.xml)))?;
        let id = |kind: MjtObjBase, name: &str| -> Result<usize, MujocoError> {
            model
                .name_to_id(kind, name)
                .ok_or_else(|| MujocoError::Compile(format!("compiled model lacks '{name}'")))
        };
        let ngeom = model.ffi().ngeom as usize;
        let mut geom_owner = vec![usize::MAX; ngeom];
        for (n, &owner) in mjcf.geom_owner.iter().enumerate() {
            geom_owner[id(MjtObjBase::mjOBJ_GEOM, &format!("g{n}"))?] = owner;
        }
        let robot_body_ids = mjcf
            .robot_body_names
            .iter()
            .map(|n| id(MjtObjBase::mjOBJ_BODY, n))
            .collect::<Result<Vec<_>, _>>()?;
        let object_body_ids = mjcf
            .object_body_names
            .iter()
            .map(|n| id(MjtObjBase::mjOBJ_BODY, n))
            .collect::<Result<Vec<_>, _>>()?;
        let joint_addr = |name: &str| -> Result<JointAddr, MujocoError> {
            let j = id(MjtObjBase::mjOBJ_JOINT, name)?;
            Ok(JointAddr { qpos: model.jnt_qposadr()[j] as usize, dof: model.jnt_dofadr()[j] as usize })
        };
        let arm = mjcf.arm_joints.iter().map(|n| joint_addr(n)).collect::<Result<Vec<_>, _>>()?;
        let gripper = mjcf.gripper_joint.as_deref().map(joint_addr).transpose()?;
        // Initial joint positions as in the rapier world: listed values, mimic joints from their leader,
        // everything clamped to its limits.
        let bodies = &spec.robot.bodies;
        let mut initial = vec![0.0; bodies.len()];
        for (name, value) in &spec.initial_positions {
            let b = spec.robot.body_of_joint(name).ok_or_else(|| unknown("joint", name))?;
            initial[b] = *value;
        }
        for (b, body) in bodies.iter().enumerate() {
            if let Some(j) = &body.joint {
                if let Some(m) = &j.mimic {
                    let l = spec.robot.body_of_joint(&m.leader).ok_or_else(|| unknown("joint", &m.leader))?;
                    initial[b] = m.multiplier * initial[l] + m.offset;
                }
                initial[b] = initial[b].clamp(j.lower, j.upper);
            }
        }
        let nv = model.ffi().nv as usize;
        let mut data = MjData::new(Box::new(model));
        for (b, body) in bodies.iter().enumerate() {
            if let Some(j) = &body.joint {
                let a = joint_addr_of(&data, &j.name)?;
                data.qpos_mut()[a.qpos] = initial[b];
            }
        }
        data.forward();
        let hold_q: Vec<f64> = arm.iter().map(|a| data.qpos()[a.qpos]).collect();
        let gripper_default = match (&mjcf.gripper_joint, gripper) {
            (Some(name), Some(_)) => {
                let b = spec.robot.body_of_joint(name).unwrap_or(0);
                let j = bodies[b].joint.as_ref();
                let mid = j.map_or(0.0, |j| 0.5 * (j.lower + j.upper));
                if initial[b] < mid {
                    GripperAction::Close
                } else {
                    GripperAction::Open
                }
            }
            _ => GripperAction::Open,
        };
        let mut world = Self {
            data,
            params,
            robot: spec.robot.clone(),
            geom_owner,
            robot_body_ids,
            object_body_ids,
            object_names: spec.objects.iter().map(|o| o.name.clone()).collect(),
            arm,
            gripper,
            ctrl: Controller { plan: None, plan_to_arm: Vec::new(), hold_q, gripper_default },
            steps: 0,
            contacts_now: Vec::new(),
            full_m: vec![0.0; nv * nv],
            q_buf: Vec::new(),
            qd_buf: Vec::new(),
            mjcf,
        };
        world.apply_controls();
        Ok(world)
    }

    /// The generated MJCF and its bookkeeping.
    pub fn mjcf(&self) -> &Mjcf {
        &self.mjcf
    }

    /// The parameters in use.
    pub fn params(&self) -> &PhysicsParams {
        &self.params
    }

    /// Simulated time since construction (s).
    pub fn time_s(&self) -> f64 {
        self.data.ffi().time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Names of the arm joints the controller tracks, in spec order.
    pub fn arm_joint_names(&self) -> Vec<String> {
        self.mjcf.arm_joints.clone()
    }

    /// Installs a plan; its time 0 is now. Joint names must be arm joints of the world. The gripper keeps its
    /// last command and joints the plan does not name keep their last targets (as in the rapier world).
    pub fn set_plan(&mut self, plan: ControlPlan) -> Result<(), PhysicsError> {
        plan.validate()?;
        let mut map = Vec::with_capacity(plan.arm.joint_names.len());
        for n in &plan.arm.joint_names {
            map.push(self.mjcf.arm_joints.iter().position(|a| a == n).ok_or_else(|| unknown("joint", n))?);
        }
        let now = self.time_s();
        if let Some(old) = &self.ctrl.plan {
            if let Some(g) = old.gripper_at(now) {
                self.ctrl.gripper_default = g;
            }
            old.arm.sample(now, &mut self.q_buf, &mut self.qd_buf);
            for (i, &a) in self.ctrl.plan_to_arm.iter().enumerate() {
                self.ctrl.hold_q[a] = self.q_buf[i];
            }
        }
        let mut shifted = plan;
        for k in &mut shifted.arm.knots {
            k.time_s += now;
        }
        for e in &mut shifted.gripper {
            e.time_s += now;
        }
        self.ctrl.plan = Some(shifted);
        self.ctrl.plan_to_arm = map;
        Ok(())
    }

    /// End time of the installed plan in world time (s); the current time without a plan.
    pub fn plan_end_s(&self) -> f64 {
        self.ctrl.plan.as_ref().map_or(self.time_s(), |p| p.end_time())
    }

    /// Sets actuator gains and controls for the current time. The arm servo is the rapier world's
    /// acceleration-level PD: stiffness (2π f)² and damping 2ζ(2π f) per unit joint inertia, scaled by the
    /// joint's current diagonal of the mass matrix (armature included), saturating at the joint's effort.
    fn apply_controls(&mut self) {
        let t = self.time_s();
        let mut q_t = self.ctrl.hold_q.clone();
        let mut qd_t = vec![0.0; self.arm.len()];
        let mut grip = self.ctrl.gripper_default;
        if let Some(plan) = &self.ctrl.plan {
            plan.arm.sample(t, &mut self.q_buf, &mut self.qd_buf);
            for (i, &a) in self.ctrl.plan_to_arm.iter().enumerate() {
                q_t[a] = self.q_buf[i];
                qd_t[a] = self.qd_buf[i];
            }
            if let Some(g) = plan.gripper_at(t) {
                grip = g;
            }
        }
        let nv = self.full_m.len().isqrt();
        // The mass matrix of the last forward pass (computed inside the last step).
        let _ = self.data.full_m(&mut self.full_m);
        let w = 2.0 * std::f64::consts::PI * self.params.arm_servo_hz;
        let (k, c) = (w * w, 2.0 * self.params.arm_damping_ratio * w);
        let mut ctrl_values = Vec::with_capacity(self.arm.len() + 1);
        {
            // SAFETY: only actuator gain/bias parameters change; sizes and addresses stay as compiled.
            let model = unsafe { self.data.model_mut() };
            // SAFETY: as above, values only.
            let gain = unsafe { model.actuator_gainprm_mut() };
            for (i, a) in self.arm.iter().enumerate() {
                let m_ii = self.full_m[a.dof * nv + a.dof];
                gain[i][0] = m_ii * k;
            }
            let bias = model.actuator_biasprm_mut();
            for (i, a) in self.arm.iter().enumerate() {
                let m_ii = self.full_m[a.dof * nv + a.dof];
                bias[i][0] = 0.0;
                bias[i][1] = -m_ii * k;
                bias[i][2] = -m_ii * c;
                // force = kp (ctrl − q) − kv q̇ with ctrl = q_t + (kv/kp) q̇_t
                ctrl_values.push(q_t[i] + c / k * qd_t[i]);
            }
        }
        if self.gripper.is_some() {
            ctrl_values.push(match grip {
                GripperAction::Open => self.params.finger_speed_mps,
                GripperAction::Close => -self.params.finger_speed_mps,
            });
        }
        let ctrl = self.data.ctrl_mut();
        for (i, v) in ctrl_values.into_iter().enumerate() {
            ctrl[i] = v;
        }
    }

    /// Advances one step (dt) under the controller.
    pub fn step(&mut self) {
        self.apply_controls();
        self.data.step();
        // Body poses of the new state (mj_step leaves them at the state before integration); contacts and
        // their forces stay those of the step just solved, as in the rapier world.
        self.data.kinematics();
        self.steps += 1;
        self.record_contacts();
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
        while self.time_s() + 0.5 * self.params.dt < end {
            self.step();
        }
    }

    fn record_contacts(&mut self) {
        self.contacts_now.clear();
        let n = self.data.ffi().ncon as usize;
        for i in 0..n {
            let c = &self.data.contact()[i];
            if c.efc_address < 0 || c.exclude != 0 {
                continue;
            }
            let (g1, g2) = (c.geom[0], c.geom[1]);
            if g1 < 0 || g2 < 0 {
                continue;
            }
            let (a, b) = (self.geom_owner[g1 as usize], self.geom_owner[g2 as usize]);
            if a == usize::MAX || b == usize::MAX {
                continue;
            }
            // Normal force in the contact frame (N).
            let force = self.data.contact_force(i)[0].max(0.0);
            let key = (a.min(b), a.max(b));
            if let Some(last) = self.contacts_now.iter_mut().find(|c| (c.a, c.b) == key) {
                last.force_n += force;
            } else {
                self.contacts_now.push(ContactNow { a: key.0, b: key.1, force_n: force });
            }
        }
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

    /// Collider owners (robot links, objects, floor), as in the rapier world.
    pub fn owners(&self) -> &[Owner] {
        &self.mjcf.owners
    }

    /// Index of the owner with this name.
    pub fn owner_index(&self, name: &str) -> Option<usize> {
        self.mjcf.owners.iter().position(|o| o.name == name)
    }

    fn body_pose(&self, id: usize) -> Isometry3<f64> {
        let p = self.data.xpos()[id];
        let q = self.data.xquat()[id];
        Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])),
        )
    }

    fn object_id(&self, name: &str) -> Result<usize, PhysicsError> {
        self.object_names
            .iter()
            .position(|n| n == name)
            .map(|i| self.object_body_ids[i])
            .ok_or_else(|| unknown("object", name))
    }

    /// Current pose of an object (`T_world_object`).
    pub fn object_pose(&self, name: &str) -> Result<Isometry3<f64>, PhysicsError> {
        Ok(self.body_pose(self.object_id(name)?))
    }

    /// Current linear velocity of an object's centre of mass (m/s, world).
    pub fn object_velocity(&self, name: &str) -> Result<Vector3<f64>, PhysicsError> {
        let id = self.object_id(name)?;
        let mut v = [0.0; 6];
        // SAFETY: valid model/data pointers, body id checked; mj_objectVelocity writes 6 numbers.
        unsafe {
            mujoco_rs::mujoco_c::mj_objectVelocity(
                self.data.model().ffi(),
                self.data.ffi(),
                MjtObjBase::mjOBJ_XBODY as i32,
                id as i32,
                &mut v,
                0,
            );
        }
        Ok(Vector3::new(v[3], v[4], v[5]))
    }

    /// Total mass of an object's body (kg), as MuJoCo computed it from the pieces and the density.
    pub fn object_mass(&self, name: &str) -> Result<f64, PhysicsError> {
        Ok(self.data.model().body_mass()[self.object_id(name)?])
    }

    /// Current world pose of a URDF link of the robot (`T_world_link`).
    pub fn link_pose(&self, link: &str) -> Result<Isometry3<f64>, PhysicsError> {
        let (b, t_body_link) = self.robot.body_of_link(link).ok_or_else(|| unknown("link", link))?;
        Ok(self.body_pose(self.robot_body_ids[b]) * t_body_link)
    }

    /// Current position of a moving joint (rad or m).
    pub fn joint_position(&self, joint: &str) -> Result<f64, PhysicsError> {
        let a = joint_addr_of(&self.data, joint).map_err(|_| unknown("joint", joint))?;
        Ok(self.data.qpos()[a.qpos])
    }

    /// Positions of the arm joints, in [`Self::arm_joint_names`] order (rad).
    pub fn arm_positions(&self) -> Vec<f64> {
        self.arm.iter().map(|a| self.data.qpos()[a.qpos]).collect()
    }

    /// Is this robot body a finger?
    pub fn is_finger_body(&self, body: usize) -> bool {
        self.robot.bodies.get(body).is_some_and(|b| b.role == crate::physics::BodyRole::Finger)
    }
}

/// MuJoCo's message with the MJCF line it names appended (the generated document is not on disk).
fn with_line(message: &str, xml: &str) -> String {
    let line = message
        .rsplit_once("line ")
        .and_then(|(_, n)| n.trim().parse::<usize>().ok())
        .and_then(|n| xml.lines().nth(n.saturating_sub(1)));
    match line {
        Some(l) => format!("{message}: {}", l.trim()),
        None => message.to_string(),
    }
}

fn joint_addr_of(data: &MjData<Box<MjModel>>, name: &str) -> Result<JointAddr, MujocoError> {
    let m = data.model();
    let j = m
        .name_to_id(MjtObjBase::mjOBJ_JOINT, name)
        .ok_or_else(|| MujocoError::Compile(format!("compiled model lacks joint '{name}'")))?;
    Ok(JointAddr { qpos: m.jnt_qposadr()[j] as usize, dof: m.jnt_dofadr()[j] as usize })
}

impl ScoredWorld for MujocoWorld {
    fn object_pose(&self, name: &str) -> Result<Isometry3<f64>, PhysicsError> {
        MujocoWorld::object_pose(self, name)
    }
    fn link_pose(&self, link: &str) -> Result<Isometry3<f64>, PhysicsError> {
        MujocoWorld::link_pose(self, link)
    }
    fn owners(&self) -> &[Owner] {
        MujocoWorld::owners(self)
    }
    fn owner_index(&self, name: &str) -> Option<usize> {
        MujocoWorld::owner_index(self, name)
    }
    fn contacts_now(&self) -> &[ContactNow] {
        MujocoWorld::contacts_now(self)
    }
    fn contact_force_now(&self, a: usize, b: usize) -> f64 {
        MujocoWorld::contact_force_now(self, a, b)
    }
    fn is_finger_body(&self, body: usize) -> bool {
        MujocoWorld::is_finger_body(self, body)
    }
    fn time_s(&self) -> f64 {
        MujocoWorld::time_s(self)
    }
    fn dt(&self) -> f64 {
        self.params.dt
    }
    fn plan_end_s(&self) -> f64 {
        MujocoWorld::plan_end_s(self)
    }
    fn step(&mut self) {
        MujocoWorld::step(self)
    }
}
