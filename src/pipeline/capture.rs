//! A simulated session: one scene instance, the robot at a joint configuration, and the true Kinect1 device.
//!
//! The true device ([`Kinect1Device::true_device`] of the session's device seed: perturbed intrinsics,
//! distortion, `T_ir_rgb` and head mounting) is the one `dsr calibrate` images, so a calibration of that
//! seed recovers exactly the camera that renders these frames. Perception never reads it.

use anyhow::Context;
use nalgebra::Isometry3;
use robots::kinect_device::DEFAULT_DEVICE_SEED;
use robots::models::system;
use robots::sensor::{Frame, FrameTruth, JointState};
use robots::{Kinect1Device, SystemModel};
use scenes::{Scene, SceneInstance};
use sim::kinect::{Kinect1Sim, NoiseParams};
use sim::render::RenderScene;

use crate::commands::render::{joint_state, FRAME_PERIOD_S};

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
    /// The true Kinect1 device (`kinect.rig` is `device.rig`) and its noise model.
    pub kinect: Kinect1Sim,
    /// The true Kinect1 with its head mounting (truth: renderer, oracle mode and scoring only).
    pub device: Kinect1Device,
    /// Seed of `device`.
    pub device_seed: u64,
    /// Arm joints J1..J7 while looking (rad).
    pub arm_q: [f64; 7],
}

impl SimSession {
    /// Instantiates `scene` with `seed` (object placement, sensor noise) on the robot's default Kinect
    /// ([`DEFAULT_DEVICE_SEED`]). `noise = false` gives ideal depth.
    pub fn new(scene: &Scene, seed: u64, noise: bool) -> anyhow::Result<Self> {
        Self::with_device(scene, seed, DEFAULT_DEVICE_SEED, noise)
    }

    /// As [`SimSession::new`] with the true device of `device_seed` ([`Kinect1Device::true_device`]).
    pub fn with_device(scene: &Scene, seed: u64, device_seed: u64, noise: bool) -> anyhow::Result<Self> {
        let inst = scene.instantiate(seed).with_context(|| format!("instantiating scene {}", scene.name))?;
        let sys = system();
        let arm_q = ARM_Q_PARKED;
        let q0 = SystemModel::compose_q(
            [inst.robot.head_pan, inst.robot.head_tilt],
            &arm_q,
            LOOK_GRIPPER_OPENING_M,
        );
        let render = RenderScene::from_instance(&inst, &sys, &q0);
        let device = Kinect1Device::true_device(&sys.tree, device_seed).context("the true Kinect1 device")?;
        let params = if noise { NoiseParams::default() } else { NoiseParams::ideal() };
        let kinect = Kinect1Sim::new(device.rig, params, seed);
        Ok(Self { inst, sys, render, kinect, device, device_seed, arm_q })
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

    /// True pose of the IR optical frame in the world at `q` (the head's kinematics, the true device's mount).
    pub fn t_world_ir(&self, q: &[f64]) -> Isometry3<f64> {
        self.inst.robot.t_world_base * self.device.t_root_ir(&self.sys, q)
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
