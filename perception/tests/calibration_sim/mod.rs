//! Shared by the calibration tests: simulate a calibration session (true device, pose set, rendered images
//! or synthetic corners, detections) with the `sim` crate, and compare estimates with the truth.

#![allow(dead_code)]

use std::io::Write;
use std::path::Path;

use nalgebra::{Isometry3, Point2, Vector2};
use perception::calibration::{
    CalibrationData, CalibrationParams, CameraId, CharucoTarget, CornerDetector, CornerObservation,
    ViewObservation,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use robots::{CameraModel, Kinect1Rig, KinematicTree};
use sim::calib_target::board::{design_mount, DESIGN_BRACKET_RAD};
use sim::calib_target::truth::nominal_camera_mounts;
use sim::calib_target::{
    capture, plan_pose_set, CalibCapture, CalibPose, CalibTruth, CaptureOptions, PoseSetOptions, TargetBoard,
};

/// Encoder noise of the simulated joint states (rad).
pub const ENCODER_NOISE_RAD: f64 = 1e-4;

/// The fixed parts of a session.
pub struct Setup {
    pub tree: KinematicTree,
    pub target: CharucoTarget,
    pub board: TargetBoard,
    pub design: Isometry3<f64>,
    pub truth: CalibTruth,
}

pub fn board_of(target: &CharucoTarget) -> TargetBoard {
    let img = target.plate_image(96).unwrap();
    let (w, h) = target.pattern_size_m();
    let m = target.margin_m;
    TargetBoard::new(img, [-m, -m], [w + 2.0 * m, h + 2.0 * m]).unwrap()
}

/// The session of true device `seed`.
pub fn setup(seed: u64) -> Setup {
    let tree = robots::models::system().tree;
    let target = CharucoTarget::default();
    let board = board_of(&target);
    let design = design_mount(&board, DESIGN_BRACKET_RAD);
    let truth = CalibTruth::from_seed(&tree, &design, seed).unwrap();
    Setup { tree, target, board, design, truth }
}

impl Setup {
    /// `n` automatic poses.
    pub fn plan(&self, n: usize, seed: u64) -> Vec<CalibPose> {
        let opts = PoseSetOptions { count: n, seed, ..Default::default() };
        plan_pose_set(&self.tree, &self.truth, &self.design, &self.board.outline(), &opts).unwrap()
    }

    /// The nominal initial guess: nominal rig, URDF mounting, designed target mount.
    pub fn nominal(&self) -> CalibrationParams {
        let rig = Kinect1Rig::nominal();
        let (t_tilt_ir, t_tilt_rgb) = nominal_camera_mounts(&self.tree).unwrap();
        CalibrationParams { ir: rig.ir, rgb: rig.rgb, t_tilt_ir, t_tilt_rgb, t_flange_target: self.design }
    }

    /// The true parameters.
    pub fn truth_params(&self) -> CalibrationParams {
        let t = &self.truth;
        CalibrationParams {
            ir: t.rig.ir,
            rgb: t.rig.rgb,
            t_tilt_ir: t.t_tilt_ir,
            t_tilt_rgb: t.t_tilt_rgb,
            t_flange_target: t.t_flange_target,
        }
    }

    fn camera(&self, cam: CameraId) -> CameraModel {
        match cam {
            CameraId::Ir => self.truth.rig.ir,
            CameraId::Rgb => self.truth.rig.rgb,
        }
    }

    /// True pixel of corner `id` in camera `cam` at true configuration `q`.
    pub fn true_pixel(&self, q: &[f64], cam: CameraId, id: u32) -> Option<Point2<f64>> {
        let t_root_cam = self.truth.t_root_camera(&self.tree, q, cam == CameraId::Rgb).unwrap();
        let t_root_target = self.truth.t_root_target(&self.tree, q).unwrap();
        let m = self.camera(cam);
        m.project(&(t_root_cam.inverse() * t_root_target * self.target.corner(id)?)).filter(|p| m.in_image(p))
    }

    /// Synthetic corners: the true projections of every corner inside the image plus `noise_px` Gaussian
    /// noise per axis; joint states with encoder noise.
    pub fn synthetic(&self, poses: &[CalibPose], noise_px: f64, seed: u64) -> CalibrationData {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = Normal::new(0.0, noise_px).unwrap();
        let enc = Normal::new(0.0, ENCODER_NOISE_RAD).unwrap();
        let mut data = CalibrationData::default();
        for (i, p) in poses.iter().enumerate() {
            data.q_measured.push(p.q.iter().map(|v| v + enc.sample(&mut rng)).collect());
            for cam in CameraId::ALL {
                let corners: Vec<CornerObservation> = (0..self.target.num_corners() as u32)
                    .filter_map(|id| {
                        self.true_pixel(&p.q, cam, id).map(|px| CornerObservation {
                            id,
                            px: px + Vector2::new(n.sample(&mut rng), n.sample(&mut rng)),
                        })
                    })
                    .collect();
                data.views.push(ViewObservation { pose: i, camera: cam, corners });
            }
        }
        data
    }

    /// Renders every pose (supersampling `ss`), detects the corners and adds `noise_px` per axis to them.
    pub fn rendered(&self, poses: &[CalibPose], noise_px: f64, ss: u32, seed: u64) -> Rendered {
        let detector = CornerDetector::new(&self.target).unwrap();
        let opts = CaptureOptions {
            seed,
            supersample: ss,
            encoder_noise_rad: ENCODER_NOISE_RAD,
            ..Default::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed + 1);
        let noise = Normal::new(0.0, noise_px).unwrap();
        let mut out = Rendered::default();
        for (i, pose) in poses.iter().enumerate() {
            let cap = capture(&self.tree, &self.truth, &self.board, pose, i, &opts).unwrap();
            out.data.q_measured.push(cap.q_measured.clone());
            for cam in CameraId::ALL {
                let k = cam.index();
                let img = match cam {
                    CameraId::Ir => cap.ir.clone(),
                    CameraId::Rgb => image::DynamicImage::ImageRgb8(cap.rgb.clone()).to_luma8(),
                };
                out.visible_corners[k] += (0..self.target.num_corners() as u32)
                    .filter(|&id| self.true_pixel(&pose.q, cam, id).is_some())
                    .count();
                match detector.detect(&img, &format!("pose {i} {}", cam.name())) {
                    Ok(corners) => {
                        out.detected_images[k] += 1;
                        let noisy = corners
                            .iter()
                            .map(|c| {
                                // A corner detected outside the true image area would be a detector
                                // artefact; keep it (the fit's gate must cope) but only score real ones.
                                if let Some(t) = self.true_pixel(&pose.q, cam, c.id) {
                                    out.corner_errors[k].push((c.px - t).norm());
                                    out.corner_bias[k] += c.px - t;
                                }
                                CornerObservation {
                                    id: c.id,
                                    px: c.px + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng)),
                                }
                            })
                            .collect();
                        out.data.views.push(ViewObservation { pose: i, camera: cam, corners: noisy });
                    }
                    Err(_) => out.data.skipped_images += 1,
                }
            }
            out.captures.push(cap);
        }
        for k in 0..2 {
            out.corner_bias[k] /= out.corner_errors[k].len().max(1) as f64;
        }
        out
    }
}

/// A rendered session.
#[derive(Default)]
pub struct Rendered {
    pub captures: Vec<CalibCapture>,
    pub data: CalibrationData,
    /// Detector error vs the true projection (px), every detected corner, per camera (IR, RGB).
    pub corner_errors: [Vec<f64>; 2],
    /// Mean signed detector error (px): checks the half-pixel convention.
    pub corner_bias: [Vector2<f64>; 2],
    /// Images in which the board was detected.
    pub detected_images: [usize; 2],
    /// Corners whose true projection is inside the image.
    pub visible_corners: [usize; 2],
}

impl Rendered {
    /// Detected corners / visible corners, per camera.
    pub fn corner_rate(&self, k: usize) -> f64 {
        self.corner_errors[k].len() as f64 / self.visible_corners[k].max(1) as f64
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

/// Largest |error| of fx, fy, cx, cy (px).
pub fn intrinsic_error(a: &CameraModel, b: &CameraModel) -> f64 {
    let (a, b) = (&a.intrinsics, &b.intrinsics);
    [a.fx - b.fx, a.fy - b.fy, a.cx - b.cx, a.cy - b.cy].iter().map(|v| v.abs()).fold(0.0, f64::max)
}

/// A one-line summary of an estimate against the truth.
pub fn summary(est: &CalibrationParams, truth: &CalibrationParams) -> String {
    let mut s = String::new();
    for (name, e, t) in [("ir", &est.ir, &truth.ir), ("rgb", &est.rgb, &truth.rgb)] {
        let (ei, ti) = (&e.intrinsics, &t.intrinsics);
        s += &format!(
            "{name}: dfx {:+.3} dfy {:+.3} dcx {:+.3} dcy {:+.3} dk1 {:+.5} dk2 {:+.5} dp1 {:+.6} dp2 {:+.6}; ",
            ei.fx - ti.fx,
            ei.fy - ti.fy,
            ei.cx - ti.cx,
            ei.cy - ti.cy,
            e.distortion.k1 - t.distortion.k1,
            e.distortion.k2 - t.distortion.k2,
            e.distortion.p1 - t.distortion.p1,
            e.distortion.p2 - t.distortion.p2
        );
    }
    for (name, a, b) in [
        ("t_tilt_ir", est.t_tilt_ir, truth.t_tilt_ir),
        ("t_tilt_rgb", est.t_tilt_rgb, truth.t_tilt_rgb),
        ("t_ir_rgb", est.t_ir_rgb(), truth.t_ir_rgb()),
        ("t_flange_target", est.t_flange_target, truth.t_flange_target),
    ] {
        let (deg, mm) = pose_error(&a, &b);
        s += &format!("{name}: {deg:.4} deg {mm:.3} mm; ");
    }
    s
}

/// Writes the corners of `data` for OpenCV's calibrateCamera (per camera: views of object points in the
/// target frame and image points), with the true and nominal intrinsics, as JSON.
pub fn export_corners(path: &Path, setup: &Setup, data: &CalibrationData) {
    let mut f = std::fs::File::create(path).unwrap();
    let cam_json = |c: &CameraModel| {
        let (k, d) = (&c.intrinsics, &c.distortion);
        format!(
            "{{\"width\":{},\"height\":{},\"fx\":{},\"fy\":{},\"cx\":{},\"cy\":{},\"k1\":{},\"k2\":{},\"p1\":{},\"p2\":{}}}",
            k.width, k.height, k.fx, k.fy, k.cx, k.cy, d.k1, d.k2, d.p1, d.p2
        )
    };
    write!(f, "{{").unwrap();
    for (ci, cam) in CameraId::ALL.iter().enumerate() {
        let truth = setup.camera(*cam);
        let nominal = match cam {
            CameraId::Ir => Kinect1Rig::nominal().ir,
            CameraId::Rgb => Kinect1Rig::nominal().rgb,
        };
        write!(
            f,
            "{}\"{}\":{{\"truth\":{},\"nominal\":{},\"views\":[",
            if ci > 0 { "," } else { "" },
            cam.name(),
            cam_json(&truth),
            cam_json(&nominal)
        )
        .unwrap();
        let mut first = true;
        for v in data.views.iter().filter(|v| v.camera == *cam && v.corners.len() >= 6) {
            let obj: Vec<String> = v
                .corners
                .iter()
                .map(|c| {
                    let p = setup.target.corner(c.id).unwrap();
                    format!("[{},{},{}]", p.x, p.y, p.z)
                })
                .collect();
            let img: Vec<String> = v.corners.iter().map(|c| format!("[{},{}]", c.px.x, c.px.y)).collect();
            write!(
                f,
                "{}{{\"obj\":[{}],\"img\":[{}]}}",
                if first { "" } else { "," },
                obj.join(","),
                img.join(",")
            )
            .unwrap();
            first = false;
        }
        write!(f, "]}}").unwrap();
    }
    writeln!(f, "}}").unwrap();
}
