//! The true state of the calibration scene: the simulated robot's true Kinect ([`Kinect1Device`], the one
//! device truth shared with `dsr render`, `dsr demo` and the experiments) and the target's true mount on the
//! flange.
//!
//! Renderers that image the scene with the true Kinect take the camera poses from
//! [`CalibTruth::t_root_camera`] (or [`Kinect1Device::t_root_ir`]), not from the URDF frames.

use nalgebra::Isometry3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robots::kinect_device::urdf_t_tilt_ir;
pub use robots::kinect_device::{random_delta, MOUNT_MAX_ROTATION_RAD, MOUNT_MAX_TRANSLATION_M};
use robots::models::names;
use robots::{Kinect1Device, Kinect1Rig, KinematicTree};

use super::CalibSceneError;

/// Largest deviation of the true target mount from its design, per axis (m).
pub const TARGET_MAX_TRANSLATION_M: f64 = 0.02;
/// Largest rotation of the true target mount about each axis (rad; 3 degrees).
pub const TARGET_MAX_ROTATION_RAD: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// Random stream of the target-mount perturbation.
const TARGET_STREAM: u64 = 0x7461_7267_6574_0001;

/// The true calibration state of the simulated robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibTruth {
    /// The true Kinect (intrinsics, distortion, `T_ir_rgb`); `device.rig`.
    pub rig: Kinect1Rig,
    /// True `T_tilt_ir`: IR optical frame in `head_tilt_link`; `device.t_tilt_ir`.
    pub t_tilt_ir: Isometry3<f64>,
    /// True `T_tilt_rgb` (= `t_tilt_ir · rig.t_ir_rgb`).
    pub t_tilt_rgb: Isometry3<f64>,
    /// True `T_flange_target`.
    pub t_flange_target: Isometry3<f64>,
}

fn model_error(e: robots::RobotError) -> CalibSceneError {
    CalibSceneError::Model(e.to_string())
}

/// `(T_tilt_ir, T_tilt_rgb)` of the URDF (the nominal mounting).
pub fn nominal_camera_mounts(
    tree: &KinematicTree,
) -> Result<(Isometry3<f64>, Isometry3<f64>), CalibSceneError> {
    let id = |n: &str| tree.link_id_or_err(n).map_err(model_error);
    let (tilt, rgb) = (id(names::HEAD_TILT)?, id(names::KINECT_RGB)?);
    let t_tilt_ir = urdf_t_tilt_ir(tree).map_err(model_error)?;
    Ok((t_tilt_ir, tree.relative_pose(&tree.zero_q(), tilt, rgb)))
}

impl CalibTruth {
    /// The true state for `device_seed`: the true device [`Kinect1Device::true_device`] and
    /// `t_flange_target_design` perturbed by up to 2 cm and 3 degrees per axis (seeded by the same number:
    /// the target is bolted to this robot's flange once).
    pub fn from_seed(
        tree: &KinematicTree,
        t_flange_target_design: &Isometry3<f64>,
        device_seed: u64,
    ) -> Result<Self, CalibSceneError> {
        let device = Kinect1Device::true_device(tree, device_seed).map_err(model_error)?;
        Ok(Self::from_device(&device, t_flange_target_design, device_seed))
    }

    /// The true state for a given true `device`, the target mount seeded by `target_seed`.
    pub fn from_device(
        device: &Kinect1Device,
        t_flange_target_design: &Isometry3<f64>,
        target_seed: u64,
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(target_seed ^ TARGET_STREAM);
        let t_flange_target = t_flange_target_design
            * random_delta(&mut rng, TARGET_MAX_TRANSLATION_M, TARGET_MAX_ROTATION_RAD);
        Self {
            rig: device.rig,
            t_tilt_ir: device.t_tilt_ir,
            t_tilt_rgb: device.t_tilt_rgb(),
            t_flange_target,
        }
    }

    /// The true Kinect as a [`Kinect1Device`].
    pub fn device(&self) -> Kinect1Device {
        Kinect1Device { rig: self.rig, t_tilt_ir: self.t_tilt_ir }
    }

    /// True `T_root_camera` of the IR (`rgb = false`) or RGB camera at system configuration `q`.
    pub fn t_root_camera(
        &self,
        tree: &KinematicTree,
        q: &[f64],
        rgb: bool,
    ) -> Result<Isometry3<f64>, CalibSceneError> {
        let tilt = tree.link_id_or_err(names::HEAD_TILT).map_err(model_error)?;
        let t = tree.link_pose(q, tilt);
        Ok(if rgb { t * self.t_tilt_rgb } else { t * self.t_tilt_ir })
    }

    /// True `T_root_target` at system configuration `q`.
    pub fn t_root_target(&self, tree: &KinematicTree, q: &[f64]) -> Result<Isometry3<f64>, CalibSceneError> {
        let flange = tree.link_id_or_err(names::FLANGE).map_err(model_error)?;
        Ok(tree.link_pose(q, flange) * self.t_flange_target)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truth_is_seeded_bounded_and_is_the_shared_true_device() {
        let tree = robots::models::system().tree;
        let design = Isometry3::translation(0.0, 0.0, 0.15);
        let a = CalibTruth::from_seed(&tree, &design, 3).unwrap();
        assert_eq!(a, CalibTruth::from_seed(&tree, &design, 3).unwrap());
        assert_ne!(a, CalibTruth::from_seed(&tree, &design, 4).unwrap());
        // One truth: the calibration scene images exactly the device the scene renderer uses.
        assert_eq!(a.device(), Kinect1Device::true_device(&tree, 3).unwrap());
        let (nom, _) = nominal_camera_mounts(&tree).unwrap();
        let d = nom.inv_mul(&a.t_tilt_ir);
        assert!(d.translation.vector.amax() <= MOUNT_MAX_TRANSLATION_M + 1e-12);
        assert!(d.rotation.angle() <= 3.0 * MOUNT_MAX_ROTATION_RAD);
        assert!(d.translation.vector.norm() > 0.0);
        let t = design.inv_mul(&a.t_flange_target);
        assert!(t.translation.vector.amax() <= TARGET_MAX_TRANSLATION_M + 1e-12);
        assert!(t.translation.vector.norm() > 0.0);
    }
}
