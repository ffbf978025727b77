//! What a trial's history records, sampled every physics step.

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use super::backend::ScoredWorld;
use crate::physics::world::OwnerKind;
use crate::physics::PhysicsError;

/// History of one trial: peak forces by contact kind and extremes of the task object's motion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialMonitor {
    /// Name of the task object (the cap or the funnel).
    pub object: String,
    /// Name of the engine.
    pub engine: String,
    /// Owner index of the task object and the engine.
    object_owner: usize,
    engine_owner: usize,
    /// Engine pose when the trial started (`T_world_engine`).
    pub t_world_engine_start: Isometry3<f64>,
    /// Largest force between a finger (pads included) and the engine (N): the gripper touching the port
    /// assembly.
    pub peak_finger_engine_n: f64,
    /// Largest force between any non-finger robot link and anything (N): a collision of the arm.
    pub peak_arm_collision_n: f64,
    /// Largest force between the task object and the engine (N).
    pub peak_object_engine_n: f64,
    /// Largest force on the robot from anything but the task object (N), and on the task object from
    /// anything but the pads (N): the "peak contact force" of the result.
    pub peak_contact_n: f64,
    /// Highest the task object's origin rose above its start (m).
    pub max_lift_m: f64,
    /// Task object origin at the start (world, m).
    pub p_object_start: Point3<f64>,
    /// Lowest depth of the funnel tip below the port rim seen (m, positive below), if a tip frame is set.
    pub max_tip_depth_m: f64,
    /// Simulated time watched (s).
    pub watched_s: f64,
}

/// Contacts weaker than this (N) are ignored as touching noise.
pub const CONTACT_NOISE_N: f64 = 0.5;

impl TrialMonitor {
    /// Starts watching `object` and `engine` in `world` now.
    pub fn new<W: ScoredWorld + ?Sized>(world: &W, object: &str, engine: &str) -> Result<Self, PhysicsError> {
        let unknown = |n: &str| PhysicsError::Unknown { kind: "object", name: n.to_string() };
        let object_owner = world.owner_index(object).ok_or_else(|| unknown(object))?;
        let engine_owner = world.owner_index(engine).ok_or_else(|| unknown(engine))?;
        let p = world.object_pose(object)?.translation.vector;
        Ok(Self {
            object: object.to_string(),
            engine: engine.to_string(),
            object_owner,
            engine_owner,
            t_world_engine_start: world.object_pose(engine)?,
            peak_finger_engine_n: 0.0,
            peak_arm_collision_n: 0.0,
            peak_object_engine_n: 0.0,
            peak_contact_n: 0.0,
            max_lift_m: 0.0,
            p_object_start: Point3::from(p),
            max_tip_depth_m: f64::NEG_INFINITY,
            watched_s: 0.0,
        })
    }

    /// Records the world's last step. `t_object_tip`: the tip frame in the object frame and `t_engine_port`
    /// the port in the engine frame, for insertion depth (pass `None` for grasps).
    pub fn observe<W: ScoredWorld + ?Sized>(
        &mut self,
        world: &W,
        tip: Option<(&Isometry3<f64>, &Isometry3<f64>)>,
    ) {
        let owners = world.owners();
        for c in world.contacts_now() {
            if c.force_n < CONTACT_NOISE_N {
                continue;
            }
            let (ka, kb) = (&owners[c.a].kind, &owners[c.b].kind);
            let robot = |k: &OwnerKind| matches!(k, OwnerKind::Robot { .. });
            let finger = |k: &OwnerKind| match k {
                OwnerKind::Robot { body, .. } => world.is_finger_body(*body),
                _ => false,
            };
            let is_obj = |i: usize| i == self.object_owner;
            let is_engine = |i: usize| i == self.engine_owner;
            if (finger(ka) && is_engine(c.b)) || (finger(kb) && is_engine(c.a)) {
                self.peak_finger_engine_n = self.peak_finger_engine_n.max(c.force_n);
            }
            if (robot(ka) && !finger(ka)) || (robot(kb) && !finger(kb)) {
                self.peak_arm_collision_n = self.peak_arm_collision_n.max(c.force_n);
            }
            if (is_obj(c.a) && is_engine(c.b)) || (is_obj(c.b) && is_engine(c.a)) {
                self.peak_object_engine_n = self.peak_object_engine_n.max(c.force_n);
            }
            let grip = (finger(ka) && is_obj(c.b)) || (finger(kb) && is_obj(c.a));
            let involves = robot(ka) || robot(kb) || is_obj(c.a) || is_obj(c.b);
            if involves && !grip {
                self.peak_contact_n = self.peak_contact_n.max(c.force_n);
            }
        }
        if let Ok(t) = world.object_pose(&self.object) {
            self.max_lift_m = self.max_lift_m.max(t.translation.z - self.p_object_start.z);
            if let (Some((t_object_tip, t_engine_port)), Ok(t_engine)) =
                (tip, world.object_pose(&self.engine))
            {
                let p_port_tip = (t_engine * t_engine_port).inverse() * (t * t_object_tip);
                self.max_tip_depth_m = self.max_tip_depth_m.max(-p_port_tip.translation.z);
            }
        }
        self.watched_s += world.dt();
    }

    /// Steps the world until its plan is over plus `settle_s`, observing every step.
    pub fn run_plan<W: ScoredWorld + ?Sized>(
        &mut self,
        world: &mut W,
        settle_s: f64,
        tip: Option<(&Isometry3<f64>, &Isometry3<f64>)>,
    ) {
        let end = world.plan_end_s() + settle_s;
        while world.time_s() + 0.5 * world.dt() < end {
            world.step();
            self.observe(world, tip);
        }
    }

    /// Engine displacement since the start: (translation m, rotation rad).
    pub fn engine_motion<W: ScoredWorld + ?Sized>(&self, world: &W) -> Result<(f64, f64), PhysicsError> {
        let t = world.object_pose(&self.engine)?;
        let d = (t.translation.vector - self.t_world_engine_start.translation.vector).norm();
        Ok((d, t.rotation.angle_to(&self.t_world_engine_start.rotation)))
    }

    /// Force between two owners now (N).
    pub(crate) fn object_owner(&self) -> usize {
        self.object_owner
    }

    pub(crate) fn engine_owner(&self) -> usize {
        self.engine_owner
    }
}
