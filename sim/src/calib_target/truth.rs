//! The true device the simulator renders with: a perturbed Kinect1 rig (`Kinect1Rig::perturbed`), a
//! perturbed mounting of the Kinect on the PTU tilt link, and the target's true mount on the flange.
//!
//! `robots` perturbs intrinsics, distortion and `T_ir_rgb` but not the Kinect's mounting on the head, so
//! this module adds it: `T_tilt_ir(true) = T_tilt_ir(URDF) · Δ`, Δ up to [`MOUNT_MAX_TRANSLATION_M`] per
//! axis and [`MOUNT_MAX_ROTATION_RAD`] about each axis. Renderers that image the scene with the "true"
//! Kinect should take the camera poses from [`CalibTruth::t_root_camera`], not from the URDF frames.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robots::models::names;
use robots::{Kinect1Rig, KinematicTree};

use super::CalibSceneError;

/// Largest deviation of the true head-to-IR mounting from the URDF, per axis (m).
pub const MOUNT_MAX_TRANSLATION_M: f64 = 0.004;
/// Largest rotation of the true head-to-IR mounting about each axis (rad; 0.5 degrees).
pub const MOUNT_MAX_ROTATION_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// Largest deviation of the true target mount from its design, per axis (m).
pub const TARGET_MAX_TRANSLATION_M: f64 = 0.02;
/// Largest rotation of the true target mount about each axis (rad; 3 degrees).
pub const TARGET_MAX_ROTATION_RAD: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// The true calibration state of the simulated robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibTruth {
    /// The true Kinect (intrinsics, distortion, `T_ir_rgb`).
    pub rig: Kinect1Rig,
    /// True `T_tilt_ir`: IR optical frame in `head_tilt_link`.
    pub t_tilt_ir: Isometry3<f64>,
    /// True `T_tilt_rgb` (= `t_tilt_ir · rig.t_ir_rgb`).
    pub t_tilt_rgb: Isometry3<f64>,
    /// True `T_flange_target`.
    pub t_flange_target: Isometry3<f64>,
}

/// `(T_tilt_ir, T_tilt_rgb)` of the URDF (the nominal mounting).
pub fn nominal_camera_mounts(
    tree: &KinematicTree,
) -> Result<(Isometry3<f64>, Isometry3<f64>), CalibSceneError> {
    let id = |n: &str| tree.link_id_or_err(n).map_err(|e| CalibSceneError::Model(e.to_string()));
    let (tilt, ir, rgb) = (id(names::HEAD_TILT)?, id(names::KINECT_IR)?, id(names::KINECT_RGB)?);
    let q = tree.zero_q();
    Ok((tree.relative_pose(&q, tilt, ir), tree.relative_pose(&q, tilt, rgb)))
}

/// A seeded perturbation with at most `t_max` per axis and `r_max` about each axis.
pub fn random_delta(rng: &mut ChaCha8Rng, t_max: f64, r_max: f64) -> Isometry3<f64> {
    let mut u = |b: f64| rng.random_range(-b..=b);
    let t = Vector3::new(u(t_max), u(t_max), u(t_max));
    let r = UnitQuaternion::from_euler_angles(u(r_max), u(r_max), u(r_max));
    Isometry3::from_parts(Translation3::from(t), r)
}

impl CalibTruth {
    /// The true state for `seed`: `Kinect1Rig::nominal().perturbed(seed)`, the URDF mounting perturbed by a
    /// seeded Δ, and `t_flange_target_design` perturbed by up to 2 cm and 3 degrees per axis.
    pub fn from_seed(
        tree: &KinematicTree,
        t_flange_target_design: &Isometry3<f64>,
        seed: u64,
    ) -> Result<Self, CalibSceneError> {
        let rig = Kinect1Rig::nominal().perturbed(seed);
        let (t_tilt_ir_nominal, _) = nominal_camera_mounts(tree)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6d6f_756e_7400_0001);
        let t_tilt_ir =
            t_tilt_ir_nominal * random_delta(&mut rng, MOUNT_MAX_TRANSLATION_M, MOUNT_MAX_ROTATION_RAD);
        let t_flange_target = t_flange_target_design
            * random_delta(&mut rng, TARGET_MAX_TRANSLATION_M, TARGET_MAX_ROTATION_RAD);
        Ok(Self { rig, t_tilt_ir, t_tilt_rgb: t_tilt_ir * rig.t_ir_rgb, t_flange_target })
    }

    /// True `T_root_camera` of the IR (`rgb = false`) or RGB camera at system configuration `q`.
    pub fn t_root_camera(
        &self,
        tree: &KinematicTree,
        q: &[f64],
        rgb: bool,
    ) -> Result<Isometry3<f64>, CalibSceneError> {
        let tilt =
            tree.link_id_or_err(names::HEAD_TILT).map_err(|e| CalibSceneError::Model(e.to_string()))?;
        let t = tree.link_pose(q, tilt);
        Ok(if rgb { t * self.t_tilt_rgb } else { t * self.t_tilt_ir })
    }

    /// True `T_root_target` at system configuration `q`.
    pub fn t_root_target(&self, tree: &KinematicTree, q: &[f64]) -> Result<Isometry3<f64>, CalibSceneError> {
        let flange = tree.link_id_or_err(names::FLANGE).map_err(|e| CalibSceneError::Model(e.to_string()))?;
        Ok(tree.link_pose(q, flange) * self.t_flange_target)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truth_is_seeded_and_bounded() {
        let tree = robots::models::system().tree;
        let design = Isometry3::translation(0.0, 0.0, 0.15);
        let a = CalibTruth::from_seed(&tree, &design, 3).unwrap();
        assert_eq!(a, CalibTruth::from_seed(&tree, &design, 3).unwrap());
        assert_ne!(a, CalibTruth::from_seed(&tree, &design, 4).unwrap());
        let (nom, _) = nominal_camera_mounts(&tree).unwrap();
        let d = nom.inv_mul(&a.t_tilt_ir);
        assert!(d.translation.vector.amax() <= MOUNT_MAX_TRANSLATION_M + 1e-12);
        assert!(d.rotation.angle() <= 3.0 * MOUNT_MAX_ROTATION_RAD);
        assert!(d.translation.vector.norm() > 0.0);
    }
}
