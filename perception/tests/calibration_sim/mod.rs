//! Shared by the calibration tests: simulate a calibration run (true device, pose set, rendered images,
//! detections) with the `sim` crate.

#![allow(dead_code)]

use nalgebra::{Isometry3, Point2};
use perception::calibration::{
    CalibrationData, CalibrationParams, CameraId, CharucoTarget, CornerDetector, CornerObservation,
    ViewObservation,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use robots::{Kinect1Rig, KinematicTree};
use sim::calib_target::board::design_mount;
use sim::calib_target::truth::nominal_camera_mounts;
use sim::calib_target::{
    capture, plan_pose_set, CalibCapture, CalibTruth, CaptureOptions, PoseSetOptions, TargetBoard,
};

/// A simulated calibration session.
pub struct SimRun {
    pub tree: KinematicTree,
    pub target: CharucoTarget,
    pub truth: CalibTruth,
    pub design: Isometry3<f64>,
    pub captures: Vec<CalibCapture>,
    pub data: CalibrationData,
    /// Detector error vs the true projection (px), every detected corner, per camera.
    pub corner_errors: [Vec<f64>; 2],
    /// Mean signed detector error (px), per camera: checks the half-pixel convention.
    pub corner_bias: [Point2<f64>; 2],
    /// Images in which the board was detected, per camera.
    pub detected_images: [usize; 2],
    /// Corners detected / corners whose true projection is inside the image, per camera.
    pub corners_found: [(usize, usize); 2],
}

pub fn board_of(target: &CharucoTarget) -> TargetBoard {
    let img = target.plate_image(96).unwrap();
    let (w, h) = target.pattern_size_m();
    let m = target.margin_m;
    TargetBoard::new(img, [-m, -m], [w + 2.0 * m, h + 2.0 * m]).unwrap()
}

/// The nominal initial guess: nominal rig, URDF mounting, designed target mount.
pub fn nominal_params(tree: &KinematicTree, design: &Isometry3<f64>) -> CalibrationParams {
    let rig = Kinect1Rig::nominal();
    let (t_tilt_ir, t_tilt_rgb) = nominal_camera_mounts(tree).unwrap();
    CalibrationParams { ir: rig.ir, rgb: rig.rgb, t_tilt_ir, t_tilt_rgb, t_flange_target: *design }
}

pub fn true_params(truth: &CalibTruth) -> CalibrationParams {
    CalibrationParams {
        ir: truth.rig.ir,
        rgb: truth.rig.rgb,
        t_tilt_ir: truth.t_tilt_ir,
        t_tilt_rgb: truth.t_tilt_rgb,
        t_flange_target: truth.t_flange_target,
    }
}

/// Simulates `poses` poses (two images each) for device `seed`, adding `corner_noise_px` Gaussian noise
/// per axis to every detected corner.
pub fn simulate(poses: usize, seed: u64, corner_noise_px: f64) -> SimRun {
    let tree = robots::models::system().tree;
    let target = CharucoTarget::default();
    let board = board_of(&target);
    let design = design_mount(&board);
    let truth = CalibTruth::from_seed(&tree, &design, seed).unwrap();
    let set = plan_pose_set(
        &tree,
        &truth,
        &design,
        &board.outline(),
        &PoseSetOptions { count: poses, seed: seed + 100, ..Default::default() },
    )
    .unwrap();
    let detector = CornerDetector::new(&target).unwrap();
    let opts = CaptureOptions { seed: seed + 200, ..Default::default() };
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 300);
    let noise = Normal::new(0.0, corner_noise_px).unwrap();
    let mut data = CalibrationData::default();
    let mut captures = Vec::new();
    let mut corner_errors = [Vec::new(), Vec::new()];
    let mut bias = [nalgebra::Vector2::zeros(); 2];
    let mut detected_images = [0; 2];
    let mut corners_found = [(0, 0); 2];
    for (i, pose) in set.iter().enumerate() {
        let cap = capture(&tree, &truth, &board, pose, i, &opts).unwrap();
        data.q_measured.push(cap.q_measured.clone());
        for cam in CameraId::ALL {
            let (img, t_root_cam, model) = match cam {
                CameraId::Ir => (cap.ir.clone(), cap.t_root_ir, truth.rig.ir),
                CameraId::Rgb => (
                    image::DynamicImage::ImageRgb8(cap.rgb.clone()).to_luma8(),
                    cap.t_root_rgb,
                    truth.rig.rgb,
                ),
            };
            let t_cam_target = t_root_cam.inverse() * cap.t_root_target;
            let truth_px = |id: u32| model.project(&(t_cam_target * target.corner(id).unwrap()));
            let k = cam.index();
            corners_found[k].1 += (0..target.num_corners() as u32)
                .filter(|&id| truth_px(id).is_some_and(|p| model.in_image(&p)))
                .count();
            match detector.detect(&img, &format!("pose {i} {}", cam.name())) {
                Ok(corners) => {
                    detected_images[k] += 1;
                    corners_found[k].0 += corners.len();
                    let noisy: Vec<CornerObservation> = corners
                        .iter()
                        .map(|c| {
                            let t = truth_px(c.id).unwrap();
                            corner_errors[k].push((c.px - t).norm());
                            bias[k] += c.px - t;
                            CornerObservation {
                                id: c.id,
                                px: c.px
                                    + nalgebra::Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng)),
                            }
                        })
                        .collect();
                    data.views.push(ViewObservation { pose: i, camera: cam, corners: noisy });
                }
                Err(_) => data.skipped_images += 1,
            }
        }
        captures.push(cap);
    }
    let corner_bias = [0, 1].map(|k| Point2::from(bias[k] / corner_errors[k].len().max(1) as f64));
    SimRun {
        tree,
        target,
        truth,
        design,
        captures,
        data,
        corner_errors,
        corner_bias,
        detected_images,
        corners_found,
    }
}

pub fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Rotation angle between two isometries (deg) and translation distance (mm).
pub fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let d = a.inv_mul(b);
    (d.rotation.angle().to_degrees(), (a.translation.vector - b.translation.vector).norm() * 1e3)
}
