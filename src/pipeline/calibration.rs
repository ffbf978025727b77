//! Calibrating the robot's Kinect before a run, as an operator would: the arm presents the ChArUco target on
//! its flange, both cameras image it, the corners are detected and every camera parameter (intrinsics,
//! distortion, head mounting of both cameras, target mount) is fitted at once.
//!
//! The simulator side renders the target with the true device of the given seed ([`CalibTruth`], the same
//! [`Kinect1Device::true_device`] the scene renderer uses); the perception side sees only images and
//! measured joint states. [`load_or_calibrate`] keeps one calibration file per device seed so later runs
//! reuse it; [`camera_belief`] turns a [`CalibrationSource`] into the parameters perception uses.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use image::DynamicImage;
use perception::calibration::{
    fit, Calibration, CalibrationData, CalibrationFile, CalibrationParams, CameraId, CharucoTarget,
    CornerDetector, FitOptions, FitReport, Optimizer, ViewObservation,
};
use robots::{Kinect1Device, Kinect1Rig, KinematicTree, SystemModel};
use serde::Serialize;
use sim::calib_target::board::{design_mount, DESIGN_BRACKET_RAD};
use sim::calib_target::truth::nominal_camera_mounts;
use sim::calib_target::{
    capture, plan_pose_set, CalibCapture, CalibPose, CalibTruth, CaptureOptions, PoseSetOptions, TargetBoard,
};

use super::estimate::{CalibrationSource, CameraBelief};

/// Settings of one calibration run.
#[derive(Clone, Debug)]
pub struct CalibrationOptions {
    /// Arm poses; each gives one RGB and one IR image.
    pub views: usize,
    /// Seed of the pose set, encoder noise and extra corner noise (not the device).
    pub seed: u64,
    /// Extra Gaussian noise added to every detected corner (px per axis).
    pub corner_noise_px: f64,
    /// Supersampling of the renders (per axis).
    pub supersample: u32,
    /// Optimiser.
    pub optimizer: Optimizer,
    /// Also write every pose's RGB and IR image into this directory.
    pub images: Option<PathBuf>,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        Self {
            views: DEMO_VIEWS,
            seed: 0,
            corner_noise_px: 0.0,
            supersample: 3,
            optimizer: Optimizer::LevenbergMarquardt,
            images: None,
        }
    }
}

/// Poses the demo calibrates from when it has no cached file (each gives an RGB and an IR image).
pub const DEMO_VIEWS: usize = 40;

/// Corner detection statistics of one camera.
#[derive(Clone, Debug, Default, Serialize)]
pub struct DetectionSummary {
    /// Images of this camera.
    pub images: usize,
    /// Images where the target was found.
    pub detected: usize,
    /// Corners detected.
    pub corners: usize,
    /// Corners inside the image by the true projection (what a perfect detector could find).
    pub visible_corners: usize,
    /// RMS distance of detected corners from their true projections (px).
    pub corner_error_rms_px: f64,
    /// Largest such distance (px).
    pub corner_error_max_px: f64,
    /// Mean detection time per image (ms).
    pub detect_ms_per_image: f64,
}

/// Everything one calibration run produced, truth included (for the simulator's error report only).
pub struct CalibrationRun {
    /// The simulated truth (device and target mount): scoring only.
    pub truth: CalibTruth,
    /// The board.
    pub target: CharucoTarget,
    /// The pose set.
    pub poses: Vec<CalibPose>,
    /// Detected corners (after the extra corner noise) and measured joint states.
    pub data: CalibrationData,
    /// Detection statistics, IR then RGB.
    pub detection: [DetectionSummary; 2],
    /// The nominal guess the fit started from.
    pub nominal: CalibrationParams,
    /// The fitted parameters.
    pub estimate: CalibrationParams,
    /// The fit's report.
    pub report: FitReport,
    /// The first pose's capture (for the overlay).
    pub first: Option<CalibCapture>,
    /// Pose planning time (s).
    pub plan_s: f64,
    /// Rendering time (s).
    pub render_s: f64,
    /// Fitting time (s).
    pub fit_s: f64,
}

/// The unit name written into calibration files of the simulated device `device_seed`.
pub fn device_id(device_seed: u64) -> String {
    format!("sim-kinect1-device-{device_seed}")
}

/// Plans the poses, renders both cameras with the true device of `device_seed`, detects the corners and fits
/// all parameters from the nominal guess.
pub fn calibrate_device(device_seed: u64, opts: &CalibrationOptions) -> anyhow::Result<CalibrationRun> {
    anyhow::ensure!(opts.views >= 3, "--views must be at least 3 (got {})", opts.views);
    anyhow::ensure!(
        opts.corner_noise_px >= 0.0 && opts.corner_noise_px.is_finite(),
        "--corner-noise-px must be >= 0"
    );
    let tree: KinematicTree = robots::models::system().tree;
    let target = CharucoTarget::default();
    let (w, h) = target.pattern_size_m();
    let m = target.margin_m;
    let board = TargetBoard::new(target.plate_image(96)?, [-m, -m], [w + 2.0 * m, h + 2.0 * m])?;
    let design = design_mount(&board, DESIGN_BRACKET_RAD);
    let truth = CalibTruth::from_seed(&tree, &design, device_seed)?;

    let t0 = Instant::now();
    let poses = plan_pose_set(
        &tree,
        &truth,
        &design,
        &board.outline(),
        &PoseSetOptions { count: opts.views, seed: opts.seed.wrapping_add(1), ..Default::default() },
    )?;
    let plan_s = t0.elapsed().as_secs_f64();
    tracing::info!(poses = poses.len(), seconds = plan_s, device_seed, "calibration pose set planned");

    let detector = CornerDetector::new(&target)?;
    let capture_opts = CaptureOptions {
        supersample: opts.supersample.max(1),
        seed: opts.seed.wrapping_add(2),
        ..Default::default()
    };
    if let Some(dir) = &opts.images {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let bar = indicatif::ProgressBar::new(poses.len() as u64);
    if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let mut data = CalibrationData::default();
    let mut det: [DetectionSummary; 2] = Default::default();
    let mut errors: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let (mut render_s, mut detect_s) = (0.0, 0.0);
    let mut first = None;
    for (i, pose) in poses.iter().enumerate() {
        let t = Instant::now();
        let cap = capture(&tree, &truth, &board, pose, i, &capture_opts)?;
        render_s += t.elapsed().as_secs_f64();
        if let Some(dir) = &opts.images {
            let p = dir.join(format!("pose_{i:04}_rgb.png"));
            cap.rgb.save(&p).with_context(|| format!("writing {}", p.display()))?;
            let p = dir.join(format!("pose_{i:04}_ir.png"));
            cap.ir.save(&p).with_context(|| format!("writing {}", p.display()))?;
        }
        data.q_measured.push(cap.q_measured.clone());
        for cam in CameraId::ALL {
            let k = cam.index();
            let (img, t_root_cam, model) = match cam {
                CameraId::Ir => (cap.ir.clone(), cap.t_root_ir, truth.rig.ir),
                CameraId::Rgb => {
                    (DynamicImage::ImageRgb8(cap.rgb.clone()).to_luma8(), cap.t_root_rgb, truth.rig.rgb)
                }
            };
            // Truth, for the detector's error statistics only.
            let t_cam_target = t_root_cam.inverse() * cap.t_root_target;
            let true_px = |id: u32| {
                target
                    .corner(id)
                    .and_then(|p| model.project(&(t_cam_target * p)))
                    .filter(|p| model.in_image(p))
            };
            det[k].images += 1;
            det[k].visible_corners +=
                (0..target.num_corners() as u32).filter(|&id| true_px(id).is_some()).count();
            let t = Instant::now();
            let found = detector.detect(&img, &format!("pose {i} {}", cam.name()));
            detect_s += t.elapsed().as_secs_f64();
            match found {
                Ok(corners) => {
                    det[k].detected += 1;
                    det[k].corners += corners.len();
                    for c in &corners {
                        if let Some(t) = true_px(c.id) {
                            errors[k].push((c.px - t).norm());
                        }
                    }
                    data.views.push(ViewObservation { pose: i, camera: cam, corners });
                }
                Err(e) => {
                    tracing::debug!(%e, "skipped");
                    data.skipped_images += 1;
                }
            }
        }
        if first.is_none() {
            first = Some(cap);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    for k in 0..2 {
        let e = &errors[k];
        det[k].corner_error_rms_px = (e.iter().map(|v| v * v).sum::<f64>() / e.len().max(1) as f64).sqrt();
        det[k].corner_error_max_px = e.iter().cloned().fold(0.0, f64::max);
        det[k].detect_ms_per_image = 1e3 * detect_s / (2 * poses.len()) as f64;
    }
    let data = data.with_corner_noise(opts.corner_noise_px, opts.seed.wrapping_add(3));

    let rig = Kinect1Rig::nominal();
    let (t_tilt_ir, t_tilt_rgb) = nominal_camera_mounts(&tree)?;
    let nominal =
        CalibrationParams { ir: rig.ir, rgb: rig.rgb, t_tilt_ir, t_tilt_rgb, t_flange_target: design };
    let t = Instant::now();
    let (estimate, report) =
        fit(&tree, &target, &data, nominal, &FitOptions { optimizer: opts.optimizer, ..Default::default() })?;
    let fit_s = t.elapsed().as_secs_f64();
    tracing::info!(
        rms_ir = report.stats[0].rms_px,
        rms_rgb = report.stats[1].rms_px,
        fit_s,
        render_s,
        "calibration fitted"
    );
    Ok(CalibrationRun {
        truth,
        target,
        poses,
        data,
        detection: det,
        nominal,
        estimate,
        report,
        first,
        plan_s,
        render_s,
        fit_s,
    })
}

impl CalibrationRun {
    /// The calibration file of this run, labelled with the device it calibrated.
    pub fn file(&self, device_seed: u64) -> CalibrationFile {
        CalibrationFile::from_fit(&self.estimate, &self.report, &self.target)
            .with_device(&device_id(device_seed))
    }
}

/// Whether [`load_or_calibrate`] read a file or made one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CacheStatus {
    /// The file existed and was of this device.
    Reused,
    /// The device was calibrated now and the file written.
    Calibrated,
}

/// The default cache file of device `device_seed` in `dir`.
pub fn cache_path(dir: &Path, device_seed: u64) -> PathBuf {
    dir.join(format!("kinect1_device_{device_seed}.toml"))
}

/// Reads the calibration at `path` if it exists (an error, naming the file, if it is corrupt or of another
/// device), else calibrates device `device_seed` with `opts` and writes it there. `recalibrate` ignores and
/// replaces an existing file.
pub fn load_or_calibrate(
    path: &Path,
    device_seed: u64,
    opts: &CalibrationOptions,
    recalibrate: bool,
) -> anyhow::Result<(Calibration, CacheStatus)> {
    let device = device_id(device_seed);
    if path.exists() && !recalibrate {
        let cal = CalibrationFile::load(path)
            .and_then(|c| c.expect_device(&device, path).map(|_| c))
            .with_context(|| {
                format!(
                    "cached calibration {} is unusable: delete it or pass --recalibrate to calibrate again",
                    path.display()
                )
            })?;
        tracing::info!(path = %path.display(), device, "reusing cached calibration");
        return Ok((cal, CacheStatus::Reused));
    }
    tracing::info!(path = %path.display(), device, views = opts.views, "calibrating the Kinect");
    let run = calibrate_device(device_seed, opts)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    run.file(device_seed).save(path)?;
    // Read back what was written, so a cached and a fresh run use bit-identical parameters.
    let cal = CalibrationFile::load(path)?;
    Ok((cal, CacheStatus::Calibrated))
}

/// Where [`camera_belief`] found a calibration.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationUsed {
    /// The calibration file, for `CalibrationSource::Calibrated`.
    pub path: Option<PathBuf>,
    /// Reused or made now.
    pub status: Option<CacheStatus>,
    /// RMS reprojection residual of the file, IR and RGB (px).
    pub rms_px: Option<[f64; 2]>,
    /// Wall time spent getting the parameters (s): loading, or calibrating.
    pub seconds: f64,
}

/// The camera parameters perception uses for `source` on the robot with the true device `device`
/// (`device_seed`): nominal (URDF + data sheet), calibrated (the file at `calibration_file`, made with
/// `opts` if missing) or oracle (the true device, reported as such).
pub fn camera_belief(
    source: CalibrationSource,
    sys: &SystemModel,
    device: &Kinect1Device,
    device_seed: u64,
    calibration_file: &Path,
    opts: &CalibrationOptions,
    recalibrate: bool,
) -> anyhow::Result<(CameraBelief, CalibrationUsed)> {
    let t0 = Instant::now();
    let mut used = CalibrationUsed { path: None, status: None, rms_px: None, seconds: 0.0 };
    let belief = match source {
        CalibrationSource::Nominal => CameraBelief::nominal(sys),
        CalibrationSource::Oracle => CameraBelief::oracle(device),
        CalibrationSource::Calibrated => {
            let (cal, status) = load_or_calibrate(calibration_file, device_seed, opts, recalibrate)?;
            used.path = Some(calibration_file.to_path_buf());
            used.status = Some(status);
            used.rms_px = Some([cal.file.residuals.ir.rms_px, cal.file.residuals.rgb.rms_px]);
            CameraBelief::calibrated(&cal)
        }
    };
    used.seconds = t0.elapsed().as_secs_f64();
    Ok((belief, used))
}
