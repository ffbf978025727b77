//! The field of view a cloud was measured in: which points a sensor could have returned at all.

use nalgebra::{Isometry3, Point3};
use robots::CameraModel;
use serde::{Deserialize, Serialize};

/// A camera a cloud's points had to be seen by, and where it stood.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewCameraPose {
    /// The camera (intrinsics, distortion, image size).
    pub camera: CameraModel,
    /// `p_camera = t_camera_cloud * p_cloud` (optical frame: x right, y down, z forward).
    pub t_camera_cloud: Isometry3<f64>,
}

impl ViewCameraPose {
    /// True when `p_cloud` is in front of the camera and projects at least `margin_px` inside its image.
    pub fn sees(&self, p_cloud: &Point3<f64>, margin_px: f64) -> bool {
        self.sees_in_camera(&(self.t_camera_cloud * p_cloud), margin_px)
    }

    /// [`ViewCameraPose::sees`] for a point already in the camera frame.
    fn sees_in_camera(&self, p: &Point3<f64>, margin_px: f64) -> bool {
        // Far outside the image the distortion polynomial can fold a point back in: test the normalised ray
        // against a generous bound first.
        if p.z <= 1e-6 || (p.x / p.z).abs() > 2.0 || (p.y / p.z).abs() > 2.0 {
            return false;
        }
        self.camera.project(p).is_some_and(|px| {
            px.x >= margin_px
                && px.y >= margin_px
                && px.x <= self.camera.width() as f64 - 1.0 - margin_px
                && px.y <= self.camera.height() as f64 - 1.0 - margin_px
        })
    }
}

/// The field of view of one measurement: the depth camera (and its range), and optionally the colour camera
/// whose labels the points carry (a labelled point had to be seen by both). Registration uses it to leave
/// model points the sensor could not have seen out of its model-to-scene metric: an object cut by the image
/// edge is then not judged by the part outside the image.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FieldOfView {
    /// The depth camera.
    pub depth: ViewCameraPose,
    /// Depths it measures, metres along its optical axis: (min, max).
    pub depth_range_m: (f64, f64),
    /// The colour camera the labels came from, when the points had to be seen by it too.
    pub colour: Option<ViewCameraPose>,
}

impl FieldOfView {
    /// True when the sensor could have measured `p_cloud` (cloud frame): in range of the depth camera and inside
    /// both images by `margin_px`. Occlusion is not considered.
    pub fn contains(&self, p_cloud: &Point3<f64>, margin_px: f64) -> bool {
        let p_depth = self.depth.t_camera_cloud * p_cloud;
        p_depth.z >= self.depth_range_m.0
            && p_depth.z <= self.depth_range_m.1
            && self.depth.sees_in_camera(&p_depth, margin_px)
            && self.colour.is_none_or(|c| c.sees(p_cloud, margin_px))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;

    fn kinect_like() -> CameraModel {
        robots::Kinect1Rig::nominal().ir
    }

    #[test]
    fn points_inside_the_image_and_range_are_in_view_and_others_not() {
        let cam = kinect_like();
        let fov = FieldOfView {
            depth: ViewCameraPose { camera: cam, t_camera_cloud: Isometry3::identity() },
            depth_range_m: (0.5, 4.0),
            colour: None,
        };
        let centre = cam.unproject(nalgebra::Point2::new(320.0, 240.0), 1.0);
        assert!(fov.contains(&centre, 2.0));
        assert!(!fov.contains(&Point3::new(0.0, 0.0, 0.3), 2.0), "too near");
        assert!(!fov.contains(&Point3::new(0.0, 0.0, 5.0), 2.0), "too far");
        assert!(!fov.contains(&Point3::new(0.0, 0.0, -1.0), 2.0), "behind");
        let edge = cam.unproject(nalgebra::Point2::new(639.0, 240.0), 1.0);
        assert!(fov.contains(&edge, 0.0) && !fov.contains(&edge, 2.0), "the margin");
        assert!(!fov.contains(&Point3::new(10.0, 0.0, 1.0), 0.0), "far to the side");
        // A second camera shifted right loses the left edge.
        let colour = ViewCameraPose {
            camera: cam,
            t_camera_cloud: Isometry3::from_parts(Translation3::new(-0.3, 0.0, 0.0), Default::default()),
        };
        let both = FieldOfView { colour: Some(colour), ..fov };
        let left = cam.unproject(nalgebra::Point2::new(20.0, 240.0), 1.0);
        assert!(fov.contains(&left, 2.0) && !both.contains(&left, 2.0));
    }
}
