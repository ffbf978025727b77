//! An overlay image like the paper's figure 3: the robot's kinematic skeleton and the calibration target
//! projected with the calibrated model onto a camera image, with the detected corners.

use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Point2, Point3};
use robots::models::names;
use robots::{CameraModel, KinematicTree};

use super::detect::CornerObservation;
use super::error::CalibrationError;
use super::target::CharucoTarget;

/// What to draw.
#[derive(Clone, Debug)]
pub struct OverlayInput<'a> {
    /// The camera image (drawn on a copy).
    pub image: &'a RgbImage,
    /// Calibrated camera model.
    pub camera: CameraModel,
    /// `T_root_camera` from FK at the image's joint state and the calibrated mounting.
    pub t_root_camera: Isometry3<f64>,
    /// Robot model and the joint state of the image.
    pub tree: &'a KinematicTree,
    /// System configuration of the image.
    pub q: &'a [f64],
    /// Target and its calibrated flange mount.
    pub target: &'a CharucoTarget,
    /// `T_flange_target`.
    pub t_flange_target: Isometry3<f64>,
    /// Detections in this image (drawn as red crosses), if any.
    pub detected: &'a [CornerObservation],
}

fn draw_line(img: &mut RgbImage, a: Point2<f64>, b: Point2<f64>, c: Rgb<u8>) {
    let n = ((b - a).norm().ceil() as usize).clamp(1, 4000);
    for i in 0..=n {
        let p = a + (b - a) * (i as f64 / n as f64);
        let (x, y) = (p.x.round(), p.y.round());
        if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, c);
        }
    }
}

fn draw_cross(img: &mut RgbImage, p: Point2<f64>, r: f64, c: Rgb<u8>) {
    draw_line(img, p + nalgebra::Vector2::new(-r, 0.0), p + nalgebra::Vector2::new(r, 0.0), c);
    draw_line(img, p + nalgebra::Vector2::new(0.0, -r), p + nalgebra::Vector2::new(0.0, r), c);
}

/// Draws the overlay: the arm skeleton (link origins from `iiwa_link_0` to the flange, blue), the target
/// plate outline (yellow), the projected corners (green) and the detections (red).
pub fn draw_overlay(input: &OverlayInput<'_>) -> Result<RgbImage, CalibrationError> {
    let mut img = input.image.clone();
    let t_camera_root = input.t_root_camera.inverse();
    let k = input.camera.intrinsics;
    // The distortion polynomial is only meaningful near the image; farther out it folds back, so points
    // whose undistorted projection is well outside the frame are not drawn.
    let (xmax, ymax) = (0.75 * k.width as f64 / k.fx, 0.75 * k.height as f64 / k.fy);
    let project = |p_root: &Point3<f64>| {
        let pc = t_camera_root * p_root;
        if pc.z <= 0.05 || (pc.x / pc.z).abs() > xmax || (pc.y / pc.z).abs() > ymax {
            return None;
        }
        input.camera.project(&pc)
    };
    // A 3-D segment as a polyline of its visible projected samples.
    let segment = |img: &mut RgbImage, a: &Point3<f64>, b: &Point3<f64>, c: Rgb<u8>| {
        let mut prev: Option<Point2<f64>> = None;
        for i in 0..=40 {
            let p = Point3::from(a.coords + (b.coords - a.coords) * (i as f64 / 40.0));
            let px = project(&p);
            if let (Some(u), Some(v)) = (prev, px) {
                draw_line(img, u, v, c);
            }
            prev = px;
        }
    };
    let poses = input.tree.link_poses(input.q);
    let mut chain = vec![names::ARM_BASE.to_string()];
    chain.extend((1..=7).map(|i| format!("iiwa_link_{i}")));
    chain.push(names::FLANGE.into());
    let blue = Rgb([40, 90, 255]);
    let mut prev: Option<Point3<f64>> = None;
    for name in &chain {
        let Some(id) = input.tree.link_id(name) else { continue };
        let p = Point3::from(poses[id.0].translation.vector);
        if let Some(a) = prev {
            segment(&mut img, &a, &p, blue);
        }
        if let Some(b) = project(&p) {
            draw_cross(&mut img, b, 3.0, blue);
        }
        prev = Some(p);
    }
    let flange = input
        .tree
        .link_id_or_err(names::FLANGE)
        .map_err(|e| CalibrationError::NotEnoughData(e.to_string()))?;
    let t_root_target = poses[flange.0] * input.t_flange_target;
    let outline: Vec<Point3<f64>> = input.target.plate_outline().iter().map(|p| t_root_target * p).collect();
    for i in 0..4 {
        segment(&mut img, &outline[i], &outline[(i + 1) % 4], Rgb([255, 220, 0]));
    }
    for p in input.target.corners() {
        if let Some(px) = project(&(t_root_target * p)) {
            draw_cross(&mut img, px, 4.0, Rgb([0, 230, 0]));
        }
    }
    for c in input.detected {
        draw_cross(&mut img, c.px, 2.0, Rgb([255, 0, 0]));
    }
    Ok(img)
}
