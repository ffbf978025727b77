//! The calibration target plate as a render item: a flat quad in the target frame carrying the printed
//! image ([`crate::render::ItemTexture::Planar`]).

use std::sync::Arc;

use image::GrayImage;
use nalgebra::{Isometry3, Point3};
use scenes::TriMesh;

use super::CalibSceneError;
use crate::render::{ItemTexture, RenderItem};

/// A printed plate. Target frame: printed face at z = 0 seen from -z (z points into the plate), image
/// columns along +x, rows along +y.
#[derive(Clone, Debug)]
pub struct TargetBoard {
    /// The printed image (0 = ink).
    pub image: Arc<GrayImage>,
    /// Target-frame (x, y) of the image's top-left corner (m).
    pub origin_m: [f64; 2],
    /// Printed size (m) along x and y.
    pub size_m: [f64; 2],
}

impl TargetBoard {
    /// Checks the image and size.
    pub fn new(image: GrayImage, origin_m: [f64; 2], size_m: [f64; 2]) -> Result<Self, CalibSceneError> {
        if image.width() == 0 || image.height() == 0 {
            return Err(CalibSceneError::Input("target image is empty".into()));
        }
        if !(size_m[0] > 0.0 && size_m[1] > 0.0 && size_m.iter().chain(&origin_m).all(|v| v.is_finite())) {
            return Err(CalibSceneError::Input(format!("target size {size_m:?} m must be positive")));
        }
        Ok(Self { image: Arc::new(image), origin_m, size_m })
    }

    /// Plate corners in the target frame: top-left, top-right, bottom-right, bottom-left.
    pub fn outline(&self) -> [Point3<f64>; 4] {
        let [x0, y0] = self.origin_m;
        let [w, h] = self.size_m;
        [
            Point3::new(x0, y0, 0.0),
            Point3::new(x0 + w, y0, 0.0),
            Point3::new(x0 + w, y0 + h, 0.0),
            Point3::new(x0, y0 + h, 0.0),
        ]
    }

    /// Centre of the plate in the target frame.
    pub fn centre(&self) -> Point3<f64> {
        Point3::new(self.origin_m[0] + 0.5 * self.size_m[0], self.origin_m[1] + 0.5 * self.size_m[1], 0.0)
    }

    /// The render item of the plate at `t_world_target` (both sides drawn; white albedo × print).
    pub fn render_item(&self, t_world_target: Isometry3<f64>, albedo: f32) -> RenderItem {
        let [a, b, c, d] = self.outline();
        let mesh = TriMesh { vertices: vec![a, b, c, d], triangles: vec![[0, 2, 1], [0, 3, 2]] };
        RenderItem {
            name: "calibration_target".into(),
            mesh: Arc::new(mesh),
            t_world_item: t_world_target,
            class_id: 0,
            instance_id: 1,
            color: [albedo; 3],
            texture: Some(ItemTexture::Planar {
                image: self.image.clone(),
                origin_m: [self.origin_m[0], self.origin_m[1], 0.0],
                u_axis: [1.0, 0.0, 0.0],
                v_axis: [0.0, 1.0, 0.0],
                size_m: self.size_m,
            }),
            is_robot: false,
            backface_culling: false,
        }
    }
}

/// Bracket angle of [`design_mount`] used by the tools (rad): the plate normal 45 degrees from the flange
/// axis. Measured with the default pose set (40 poses): a face-on plate (0) needs the wrist folded back
/// towards the camera and reaches only about 0.85 m from it; a side mount (90 degrees) reaches about 1.05 m
/// but the ChArUco grid detection then failed in 8 of 40 RGB images; 45 degrees reaches about 0.9 m with
/// every image detected.
pub const DESIGN_BRACKET_RAD: f64 = std::f64::consts::FRAC_PI_4;

/// The designed mount of a plate on the flange: a bracket holding the plate with its centre 0.15 m out
/// along the flange z axis and its printed face normal turned from flange +z towards flange +x by
/// `bracket_rad` (target z = -face normal, target x in the flange x-z plane).
pub fn design_mount(board: &TargetBoard, bracket_rad: f64) -> Isometry3<f64> {
    use nalgebra::{UnitQuaternion, Vector3};
    let r = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), bracket_rad)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let c = board.centre();
    // Flange position of the plate centre: (0, 0, 0.15) = t + R c.
    let t = Vector3::new(0.0, 0.0, 0.15) - r * c.coords;
    Isometry3::from_parts(t.into(), r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn design_mount_turns_the_face_and_keeps_the_centre_on_the_axis() {
        let img = GrayImage::from_pixel(10, 8, image::Luma([255]));
        let b = TargetBoard::new(img, [-0.02, -0.02], [0.4, 0.3]).unwrap();
        for (angle, normal) in
            [(0.0, nalgebra::Vector3::z()), (std::f64::consts::FRAC_PI_2, nalgebra::Vector3::x())]
        {
            let t = design_mount(&b, angle);
            let c = t * b.centre();
            assert!((c.coords - nalgebra::Vector3::new(0.0, 0.0, 0.15)).norm() < 1e-12);
            // The printed face looks along -z of the target frame.
            let n = t.rotation * -nalgebra::Vector3::z();
            assert!((n - normal).norm() < 1e-12, "{n}");
        }
        assert!(TargetBoard::new(GrayImage::new(0, 0), [0.0; 2], [1.0; 2]).is_err());
    }
}
