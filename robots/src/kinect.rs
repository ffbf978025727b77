//! The Kinect1 rig: an IR (depth) camera, an RGB camera and the IR projector, with their relative poses.
//!
//! The IR camera frame is the rig's reference (optical: x right, y down, z forward). Seen from the device,
//! the RGB camera sits 0.025 m and the projector 0.075 m to the right of the IR camera (+x of the IR frame),
//! as in `robots/urdf/torso_head.urdf`.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::camera::{CameraModel, Distortion, Intrinsics};

/// Largest deviation of [`Kinect1Rig::perturbed`] from nominal in each focal length (px).
pub const PERTURB_MAX_FOCAL_PX: f64 = 4.0;
/// Largest deviation in each principal-point coordinate (px).
pub const PERTURB_MAX_CENTRE_PX: f64 = 4.0;
/// Largest deviation of k1.
pub const PERTURB_MAX_K1: f64 = 0.02;
/// Largest deviation of k2.
pub const PERTURB_MAX_K2: f64 = 0.04;
/// Largest deviation of p1 and p2.
pub const PERTURB_MAX_P: f64 = 0.0008;
/// Largest deviation of each component of the `t_ir_rgb` translation (m).
pub const PERTURB_MAX_TRANSLATION_M: f64 = 0.003;
/// Largest rotation of `t_ir_rgb` about each axis (rad; 0.4 degrees).
pub const PERTURB_MAX_ROTATION_RAD: f64 = 0.4 * std::f64::consts::PI / 180.0;
/// Largest deviation of each component of the projector offset (m).
pub const PERTURB_MAX_PROJECTOR_M: f64 = 0.001;

/// Nominal IR-to-RGB offset along +x of the IR frame (m).
pub const NOMINAL_IR_RGB_BASELINE_M: f64 = 0.025;
/// Nominal IR-to-projector offset along +x of the IR frame (m): the depth triangulation baseline.
pub const NOMINAL_IR_PROJECTOR_BASELINE_M: f64 = 0.075;

/// A Kinect1: two cameras and a projector.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Kinect1Rig {
    /// IR (depth) camera; depth images are in this camera.
    pub ir: CameraModel,
    /// RGB camera.
    pub rgb: CameraModel,
    /// `T_ir_rgb`: pose of the RGB optical frame in the IR optical frame.
    pub t_ir_rgb: Isometry3<f64>,
    /// `T_ir_projector`: pose of the projector (optical axes) in the IR optical frame.
    pub t_ir_projector: Isometry3<f64>,
    /// Closest valid depth (m).
    pub min_range_m: f64,
    /// Farthest valid depth (m).
    pub max_range_m: f64,
}

impl Kinect1Rig {
    /// The nominal device: a published real Kinect1 calibration (IR fx 582.93 fy 582.27 cx 316.09 cy 244.28;
    /// RGB fx 514.54 fy 513.99 cx 311.53 cy 254.08; 640x480), mild distortion of the size real units show,
    /// the URDF's camera layout and a 0.5..4.0 m range.
    pub fn nominal() -> Self {
        let ir = CameraModel {
            intrinsics: Intrinsics {
                width: 640,
                height: 480,
                fx: 582.93,
                fy: 582.27,
                cx: 316.09,
                cy: 244.28,
            },
            distortion: Distortion { k1: -0.09, k2: 0.21, p1: -0.0006, p2: 0.0011, k3: 0.0 },
        };
        let rgb = CameraModel {
            intrinsics: Intrinsics {
                width: 640,
                height: 480,
                fx: 514.54,
                fy: 513.99,
                cx: 311.53,
                cy: 254.08,
            },
            distortion: Distortion { k1: 0.10, k2: -0.15, p1: 0.0012, p2: -0.0008, k3: 0.0 },
        };
        Self {
            ir,
            rgb,
            t_ir_rgb: Isometry3::translation(NOMINAL_IR_RGB_BASELINE_M, 0.0, 0.0),
            t_ir_projector: Isometry3::translation(NOMINAL_IR_PROJECTOR_BASELINE_M, 0.0, 0.0),
            min_range_m: 0.5,
            max_range_m: 4.0,
        }
    }

    /// A seeded "true" device deviating from `self` the way units do from a nominal calibration: focal
    /// lengths and principal points by up to 4 px, k1 by up to 0.02, k2 by up to 0.04, p1/p2 by up to 8e-4,
    /// `t_ir_rgb` by up to 3 mm per axis and 0.4 degrees about each axis, the projector by up to 1 mm.
    /// Every deviation is uniform within the bound named by the `PERTURB_MAX_*` constants. Same seed, same
    /// device.
    pub fn perturbed(&self, seed: u64) -> Kinect1Rig {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut u = |bound: f64| rng.random_range(-bound..=bound);
        let camera = |c: &CameraModel, u: &mut dyn FnMut(f64) -> f64| {
            let mut c = *c;
            c.intrinsics.fx += u(PERTURB_MAX_FOCAL_PX);
            c.intrinsics.fy += u(PERTURB_MAX_FOCAL_PX);
            c.intrinsics.cx += u(PERTURB_MAX_CENTRE_PX);
            c.intrinsics.cy += u(PERTURB_MAX_CENTRE_PX);
            c.distortion.k1 += u(PERTURB_MAX_K1);
            c.distortion.k2 += u(PERTURB_MAX_K2);
            c.distortion.p1 += u(PERTURB_MAX_P);
            c.distortion.p2 += u(PERTURB_MAX_P);
            c
        };
        let ir = camera(&self.ir, &mut u);
        let rgb = camera(&self.rgb, &mut u);
        let dt = Vector3::new(
            u(PERTURB_MAX_TRANSLATION_M),
            u(PERTURB_MAX_TRANSLATION_M),
            u(PERTURB_MAX_TRANSLATION_M),
        );
        let r = PERTURB_MAX_ROTATION_RAD;
        let dr = UnitQuaternion::from_euler_angles(u(r), u(r), u(r));
        let t_ir_rgb = Isometry3::from_parts(
            Translation3::from(self.t_ir_rgb.translation.vector + dt),
            dr * self.t_ir_rgb.rotation,
        );
        let dp =
            Vector3::new(u(PERTURB_MAX_PROJECTOR_M), u(PERTURB_MAX_PROJECTOR_M), u(PERTURB_MAX_PROJECTOR_M));
        let t_ir_projector = Isometry3::from_parts(
            Translation3::from(self.t_ir_projector.translation.vector + dp),
            self.t_ir_projector.rotation,
        );
        Kinect1Rig { ir, rgb, t_ir_rgb, t_ir_projector, ..*self }
    }

    /// The IR-camera-to-projector baseline length (m), which sets depth quantisation.
    pub fn baseline_m(&self) -> f64 {
        self.t_ir_projector.translation.vector.norm()
    }

    /// `T_rgb_ir`: the IR frame seen from the RGB camera.
    pub fn t_rgb_ir(&self) -> Isometry3<f64> {
        self.t_ir_rgb.inverse()
    }
}

impl Default for Kinect1Rig {
    fn default() -> Self {
        Self::nominal()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nominal_intrinsics_are_the_published_ones() {
        let k = Kinect1Rig::nominal();
        assert_eq!((k.ir.intrinsics.fx, k.ir.intrinsics.cy), (582.93, 244.28));
        assert_eq!((k.rgb.intrinsics.fy, k.rgb.intrinsics.cx), (513.99, 311.53));
        assert!((k.baseline_m() - 0.075).abs() < 1e-15);
    }

    #[test]
    fn nominal_distortion_is_invertible_over_the_image() {
        let k = Kinect1Rig::nominal();
        for cam in [k.ir, k.rgb] {
            for (u, v) in [(0.0, 0.0), (639.0, 0.0), (0.0, 479.0), (639.0, 479.0), (320.0, 240.0)] {
                let px = nalgebra::Point2::new(u, v);
                let back = cam.project(&cam.unproject(px, 1.0)).unwrap();
                assert!((back - px).norm() < 1e-3);
            }
        }
    }
}
