//! A simulated session: one scene instance, the robot at a joint configuration, and the true Kinect1 device.

use anyhow::Context;
use nalgebra::Isometry3;
use robots::models::system;
use robots::sensor::{Frame, FrameTruth, JointState};
use robots::{Kinect1Rig, SystemModel};
use scenes::{Scene, SceneInstance};
use sim::kinect::{Kinect1Sim, NoiseParams};
use sim::render::RenderScene;

use crate::commands::render::{joint_state, t_world_ir, FRAME_PERIOD_S};

/// Gripper opening while only looking (m).
const LOOK_GRIPPER_OPENING_M: f64 = 0.05;

/// An arm pose folded beside the table, out of the head camera's view of the task objects (J1..J7, rad).
pub const ARM_Q_PARKED: [f64; 7] = [-1.2, -0.6, 0.0, -1.9, 0.0, 1.0, 0.0];

/// The simulator side of a run: everything here is truth, read by the renderer and by scoring only.
pub struct SimSession {
    /// The scene instance (true object poses).
    pub inst: SceneInstance,
    /// The assembled robot model.
    pub sys: SystemModel,
    /// Render geometry (scene + robot links at the current configuration).
    pub render: RenderScene,
    /// The true Kinect1 device and its noise model.
    pub kinect: Kinect1Sim,
    /// Arm joints J1..J7 while looking (rad).
    pub arm_q: [f64; 7],
}

impl SimSession {
    /// Instantiates `scene` with `seed` (object placement, the true device's deviation from nominal, sensor
    /// noise). `noise = false` gives ideal depth.
    pub fn new(scene: &Scene, seed: u64, noise: bool) -> anyhow::Result<Self> {
        let inst = scene.instantiate(seed).with_context(|| format!("instantiating scene {}", scene.name))?;
        let sys = system();
        let arm_q = ARM_Q_PARKED;
        let q0 = SystemModel::compose_q(
            [inst.robot.head_pan, inst.robot.head_tilt],
            &arm_q,
            LOOK_GRIPPER_OPENING_M,
        );
        let render = RenderScene::from_instance(&inst, &sys, &q0);
        let rig = Kinect1Rig::nominal().perturbed(seed);
        let params = if noise { NoiseParams::default() } else { NoiseParams::ideal() };
        let kinect = Kinect1Sim::new(rig, params, seed);
        Ok(Self { inst, sys, render, kinect, arm_q })
    }

    /// The head poses (pan, tilt) of the scene's camera trajectory, at least one.
    pub fn head_poses(&self) -> Vec<(f64, f64)> {
        let head = self.inst.camera_trajectory.head_poses();
        if head.is_empty() {
            vec![(self.inst.robot.head_pan, self.inst.robot.head_tilt)]
        } else {
            head
        }
    }

    /// The system configuration with the head at (pan, tilt), rad.
    pub fn q_looking(&self, pan: f64, tilt: f64) -> Vec<f64> {
        SystemModel::compose_q([pan, tilt], &self.arm_q, LOOK_GRIPPER_OPENING_M)
    }

    /// The joint state a robot driver publishes for `q` (what perception sees; no truth).
    pub fn joint_state(&self, q: &[f64]) -> JointState {
        joint_state(&self.sys, q)
    }

    /// True pose of the IR optical frame in the world at `q` (the head's kinematics, the mount as built).
    pub fn t_world_ir(&self, q: &[f64]) -> Isometry3<f64> {
        t_world_ir(&self.sys, &self.inst.robot.t_world_base, q)
    }

    /// Captures frame `index` with the head at (pan, tilt).
    pub fn capture(&mut self, index: u64, pan: f64, tilt: f64) -> (Frame, FrameTruth) {
        let q = self.q_looking(pan, tilt);
        self.render.set_robot(&self.sys, &self.inst.robot.t_world_base, &q);
        let pose = self.t_world_ir(&q);
        let joints = self.joint_state(&q);
        self.kinect.capture(&self.render, &pose, index, index as f64 * FRAME_PERIOD_S, joints)
    }
}
