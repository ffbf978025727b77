//! The Kinect1 as built into the robot: the rig (intrinsics, distortion, `T_ir_rgb`, projector) and its
//! mounting on the head's tilt link, `T_tilt_ir`.
//!
//! [`Kinect1Device::nominal`] is what the data sheet and the URDF say; [`Kinect1Device::true_device`] is
//! the seeded unit the simulator renders with (the one truth shared by `dsr render`, `dsr demo`,
//! `dsr calibrate` and the experiments). Perception must not read the true device: it uses the nominal one,
//! a calibration fitted from images, or — reported as an oracle — this truth.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::RobotError;
use crate::kinect::Kinect1Rig;
use crate::kinematics::KinematicTree;
use crate::models::{names, SystemModel};

/// Largest deviation of the true head-to-IR mounting from the URDF, per axis (m).
pub const MOUNT_MAX_TRANSLATION_M: f64 = 0.004;
/// Largest rotation of the true head-to-IR mounting about each axis (rad; 0.5 degrees).
pub const MOUNT_MAX_ROTATION_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// The device seed used when none is given: the robot has one Kinect, whatever scene it looks at.
pub const DEFAULT_DEVICE_SEED: u64 = 0;

/// Random stream of the mounting perturbation (distinct from the rig's stream of the same seed).
const MOUNT_STREAM: u64 = 0x6d6f_756e_7400_0001;

/// A Kinect1 and how it sits on the head.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Kinect1Device {
    /// Cameras, distortion, `T_ir_rgb` and projector.
    pub rig: Kinect1Rig,
    /// `T_tilt_ir`: the IR optical frame in `head_tilt_link`.
    pub t_tilt_ir: Isometry3<f64>,
}

/// `T_tilt_ir` of the URDF (the designed mounting). Errors if `tree` lacks the head tilt or IR link.
pub fn urdf_t_tilt_ir(tree: &KinematicTree) -> Result<Isometry3<f64>, RobotError> {
    let tilt = tree.link_id_or_err(names::HEAD_TILT)?;
    let ir = tree.link_id_or_err(names::KINECT_IR)?;
    Ok(tree.relative_pose(&tree.zero_q(), tilt, ir))
}

/// A seeded rigid perturbation: each translation component uniform in ±`t_max` (m), rotation by Euler
/// angles each uniform in ±`r_max` (rad).
pub fn random_delta(rng: &mut ChaCha8Rng, t_max: f64, r_max: f64) -> Isometry3<f64> {
    let mut u = |b: f64| rng.random_range(-b..=b);
    let t = Vector3::new(u(t_max), u(t_max), u(t_max));
    let r = UnitQuaternion::from_euler_angles(u(r_max), u(r_max), u(r_max));
    Isometry3::from_parts(Translation3::from(t), r)
}

impl Kinect1Device {
    /// The data-sheet rig ([`Kinect1Rig::nominal`]) at the URDF mounting.
    pub fn nominal(tree: &KinematicTree) -> Result<Self, RobotError> {
        Ok(Self { rig: Kinect1Rig::nominal(), t_tilt_ir: urdf_t_tilt_ir(tree)? })
    }

    /// The simulated robot's true Kinect for `device_seed`: `Kinect1Rig::nominal().perturbed(device_seed)`
    /// mounted at `T_tilt_ir(URDF) · Δ`, Δ up to [`MOUNT_MAX_TRANSLATION_M`] per axis and
    /// [`MOUNT_MAX_ROTATION_RAD`] about each axis. Same seed, same device.
    pub fn true_device(tree: &KinematicTree, device_seed: u64) -> Result<Self, RobotError> {
        let rig = Kinect1Rig::nominal().perturbed(device_seed);
        let mut rng = ChaCha8Rng::seed_from_u64(device_seed ^ MOUNT_STREAM);
        let delta = random_delta(&mut rng, MOUNT_MAX_TRANSLATION_M, MOUNT_MAX_ROTATION_RAD);
        Ok(Self { rig, t_tilt_ir: urdf_t_tilt_ir(tree)? * delta })
    }

    /// `T_tilt_rgb` (= `T_tilt_ir · T_ir_rgb`).
    pub fn t_tilt_rgb(&self) -> Isometry3<f64> {
        self.t_tilt_ir * self.rig.t_ir_rgb
    }

    /// `T_root_ir` at system configuration `q` (the system model's root, `torso_base`).
    pub fn t_root_ir(&self, sys: &SystemModel, q: &[f64]) -> Isometry3<f64> {
        sys.tree.link_pose(q, sys.links.head_tilt) * self.t_tilt_ir
    }

    /// `T_root_rgb` at system configuration `q`.
    pub fn t_root_rgb(&self, sys: &SystemModel, q: &[f64]) -> Isometry3<f64> {
        self.t_root_ir(sys, q) * self.rig.t_ir_rgb
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn true_device_is_seeded_bounded_and_moves_the_mount() {
        let sys = crate::models::system();
        let a = Kinect1Device::true_device(&sys.tree, 3).unwrap();
        assert_eq!(a, Kinect1Device::true_device(&sys.tree, 3).unwrap());
        assert_ne!(a, Kinect1Device::true_device(&sys.tree, 4).unwrap());
        assert_eq!(a.rig, Kinect1Rig::nominal().perturbed(3));
        let nominal = Kinect1Device::nominal(&sys.tree).unwrap();
        let d = nominal.t_tilt_ir.inv_mul(&a.t_tilt_ir);
        assert!(d.translation.vector.amax() <= MOUNT_MAX_TRANSLATION_M + 1e-12);
        assert!(d.translation.vector.norm() > 1e-5);
        assert!(d.rotation.angle() <= 3f64.sqrt() * MOUNT_MAX_ROTATION_RAD + 1e-12);
        assert!(d.rotation.angle() > 1e-5);
    }

    #[test]
    fn nominal_device_matches_the_urdf_camera_frames() {
        let sys = crate::models::system();
        let n = Kinect1Device::nominal(&sys.tree).unwrap();
        let mut q = sys.tree.zero_q();
        q[0] = 0.3;
        q[1] = -0.6;
        let ir = sys.tree.link_pose(&q, sys.links.kinect_ir);
        let rgb = sys.tree.link_pose(&q, sys.links.kinect_rgb);
        assert!(ir.inv_mul(&n.t_root_ir(&sys, &q)).translation.vector.norm() < 1e-12);
        assert!(rgb.inv_mul(&n.t_root_rgb(&sys, &q)).translation.vector.norm() < 1e-12);
        assert!(rgb.rotation.angle_to(&n.t_root_rgb(&sys, &q).rotation) < 1e-12);
    }

    #[test]
    fn a_tree_without_a_head_is_a_clear_error() {
        let arm = crate::models::iiwa14();
        let e = Kinect1Device::true_device(&arm, 0).unwrap_err();
        assert!(e.to_string().contains(names::HEAD_TILT), "{e}");
    }
}
