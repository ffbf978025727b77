//! `dsr calibrate`: simultaneous intrinsic and extrinsic calibration of the simulated Kinect1's IR and RGB
//! cameras from a ChArUco target on the iiwa flange. Plans an automatic pose set, renders each pose's RGB
//! and IR image with the true (seeded) device, detects the corners, fits every parameter at once from the
//! nominal guess, writes the TOML calibration file and an overlay image, and reports the residuals and —
//! because this is a simulation — the errors against the true device.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, ValueEnum};
use perception::calibration::{
    draw_overlay, CalibrationData, CalibrationFile, CameraId, CharucoTarget, Optimizer, OverlayInput,
};
use robots::Kinect1Rig;
use serde::Serialize;
use sim::calib_target::CalibTruth;

use crate::pipeline::calibration::{calibrate_device, CalibrationOptions, CalibrationRun, DetectionSummary};

/// Which optimiser to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OptimizerArg {
    /// Levenberg-Marquardt (fast; the default).
    Lm,
    /// L-BFGS-B with bounds around the nominal values (the paper's choice; slow).
    Lbfgsb,
}

/// Arguments of `dsr calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Calibration file to write (TOML).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of arm poses; each gives one RGB and one IR image.
    #[arg(long, default_value_t = 120)]
    pub views: usize,
    /// Seed of the pose set, encoder noise and extra corner noise; also the device seed unless
    /// `--device-seed` is given.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Device seed: the true Kinect is `robots::Kinect1Device::true_device(seed)` (perturbed intrinsics,
    /// distortion, `T_ir_rgb` and head mounting), the same device `dsr render` and `dsr demo --device-seed`
    /// image; default: `--seed`.
    #[arg(long)]
    pub device_seed: Option<u64>,
    /// Extra Gaussian noise added to every detected corner (px per axis).
    #[arg(long, default_value_t = 0.0)]
    pub corner_noise_px: f64,
    /// Supersampling of the renders (per axis).
    #[arg(long, default_value_t = 3)]
    pub supersample: u32,
    /// Optimiser.
    #[arg(long, value_enum, default_value_t = OptimizerArg::Lm)]
    pub optimizer: OptimizerArg,
    /// Overlay image (projected robot skeleton, target and detections on the first pose's RGB image);
    /// default: next to `--out` as `<stem>_overlay.png`.
    #[arg(long)]
    pub overlay: Option<PathBuf>,
    /// Also write every pose's RGB and IR image into this directory.
    #[arg(long)]
    pub images: Option<PathBuf>,
    /// Write the detected corners as JSON for `perception/tests/calibration_opencv.py`.
    #[arg(long)]
    pub export_corners: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Serialize)]
struct CameraErrors {
    fx_px: f64,
    fy_px: f64,
    cx_px: f64,
    cy_px: f64,
    k1: f64,
    k2: f64,
    p1: f64,
    p2: f64,
    mount_deg: f64,
    mount_mm: f64,
    mean_residual_px: f64,
    rms_residual_px: f64,
    rejected_corners: usize,
}

#[derive(Debug, Serialize)]
struct Summary {
    out: PathBuf,
    overlay: PathBuf,
    seed: u64,
    poses: usize,
    depth_range_m: [f64; 2],
    tilt_range_deg: [f64; 2],
    detection: [DetectionSummary; 2],
    optimizer: String,
    converged: bool,
    termination: String,
    initial_rms_px: f64,
    fit_s: f64,
    render_s: f64,
    plan_s: f64,
    ir: CameraErrors,
    rgb: CameraErrors,
    nominal_ir_max_fc_error_px: f64,
    nominal_rgb_max_fc_error_px: f64,
    t_ir_rgb_error: [f64; 2],
    target_mount_error: [f64; 2],
}

fn pose_error(a: &nalgebra::Isometry3<f64>, b: &nalgebra::Isometry3<f64>) -> (f64, f64) {
    (a.inv_mul(b).rotation.angle().to_degrees(), (a.translation.vector - b.translation.vector).norm() * 1e3)
}

fn max_fc(a: &robots::CameraModel, b: &robots::CameraModel) -> f64 {
    let (a, b) = (&a.intrinsics, &b.intrinsics);
    [a.fx - b.fx, a.fy - b.fy, a.cx - b.cx, a.cy - b.cy].iter().map(|v| v.abs()).fold(0.0, f64::max)
}

fn export_corners(
    path: &Path,
    target: &CharucoTarget,
    truth: &CalibTruth,
    data: &CalibrationData,
) -> anyhow::Result<()> {
    let cam = |c: &robots::CameraModel| {
        let (k, d) = (&c.intrinsics, &c.distortion);
        serde_json::json!({"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy,
            "k1": d.k1, "k2": d.k2, "p1": d.p1, "p2": d.p2})
    };
    let nominal = Kinect1Rig::nominal();
    let mut out = serde_json::Map::new();
    for (id, t, n) in [(CameraId::Ir, truth.rig.ir, nominal.ir), (CameraId::Rgb, truth.rig.rgb, nominal.rgb)]
    {
        let views: Vec<serde_json::Value> = data
            .views
            .iter()
            .filter(|v| v.camera == id && v.corners.len() >= perception::calibration::MIN_CORNERS_PER_VIEW)
            .map(|v| {
                let obj: Vec<[f64; 3]> =
                    v.corners.iter().filter_map(|c| target.corner(c.id)).map(|p| [p.x, p.y, p.z]).collect();
                let img: Vec<[f64; 2]> = v.corners.iter().map(|c| [c.px.x, c.px.y]).collect();
                serde_json::json!({"obj": obj, "img": img})
            })
            .collect();
        out.insert(
            id.name().into(),
            serde_json::json!({"truth": cam(&t), "nominal": cam(&n), "views": views}),
        );
    }
    std::fs::write(path, serde_json::to_string(&out)?).with_context(|| format!("writing {}", path.display()))
}

/// Runs `dsr calibrate`.
pub fn run(args: &CalibrateArgs) -> anyhow::Result<()> {
    let optimizer = match args.optimizer {
        OptimizerArg::Lm => Optimizer::LevenbergMarquardt,
        OptimizerArg::Lbfgsb => Optimizer::Lbfgsb,
    };
    let opts = CalibrationOptions {
        views: args.views,
        seed: args.seed,
        corner_noise_px: args.corner_noise_px,
        supersample: args.supersample,
        optimizer,
        images: args.images.clone(),
    };
    let device_seed = args.device_seed.unwrap_or(args.seed);
    let tree = robots::models::system().tree;
    let run = calibrate_device(device_seed, &opts)?;
    let CalibrationRun {
        truth,
        target,
        poses,
        data,
        detection: det,
        nominal,
        estimate: est,
        report,
        first,
        plan_s,
        render_s,
        fit_s,
    } = &run;
    let (truth, est, plan_s, render_s, fit_s) = (*truth, *est, *plan_s, *render_s, *fit_s);
    if let Some(p) = &args.export_corners {
        export_corners(p, target, &truth, data)?;
    }
    let file = run.file(device_seed);
    file.save(&args.out)?;

    let overlay_path = args.overlay.clone().unwrap_or_else(|| {
        let stem =
            args.out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "calib".into());
        args.out.with_file_name(format!("{stem}_overlay.png"))
    });
    if let Some(cap) = first {
        let cal = CalibrationFile::load(&args.out)?;
        let detected: Vec<_> = data
            .views
            .iter()
            .find(|v| v.pose == 0 && v.camera == CameraId::Rgb)
            .map(|v| v.corners.clone())
            .unwrap_or_default();
        let img = draw_overlay(&OverlayInput {
            image: &cap.rgb,
            camera: est.rgb,
            t_root_camera: cal.t_root_camera(&tree, &cap.q_measured, CameraId::Rgb)?,
            tree: &tree,
            q: &cap.q_measured,
            target,
            t_flange_target: est.t_flange_target,
            detected: &detected,
        })?;
        img.save(&overlay_path).with_context(|| format!("writing {}", overlay_path.display()))?;
    }

    let cam_errors = |id: CameraId| {
        let (e, t) = (
            est.camera(id),
            match id {
                CameraId::Ir => &truth.rig.ir,
                CameraId::Rgb => &truth.rig.rgb,
            },
        );
        let true_mount = if id == CameraId::Ir { truth.t_tilt_ir } else { truth.t_tilt_rgb };
        let (deg, mm) = pose_error(est.t_tilt_camera(id), &true_mount);
        let st = report.stats[id.index()];
        CameraErrors {
            fx_px: e.intrinsics.fx - t.intrinsics.fx,
            fy_px: e.intrinsics.fy - t.intrinsics.fy,
            cx_px: e.intrinsics.cx - t.intrinsics.cx,
            cy_px: e.intrinsics.cy - t.intrinsics.cy,
            k1: e.distortion.k1 - t.distortion.k1,
            k2: e.distortion.k2 - t.distortion.k2,
            p1: e.distortion.p1 - t.distortion.p1,
            p2: e.distortion.p2 - t.distortion.p2,
            mount_deg: deg,
            mount_mm: mm,
            mean_residual_px: st.mean_px,
            rms_residual_px: st.rms_px,
            rejected_corners: st.rejected,
        }
    };
    let (a, b) = pose_error(&est.t_ir_rgb(), &truth.rig.t_ir_rgb);
    let (c, d) = pose_error(&est.t_flange_target, &truth.t_flange_target);
    let depths: Vec<f64> = poses.iter().map(|p| p.depth_m).collect();
    let tilts: Vec<f64> = poses.iter().map(|p| p.tilt_rad.to_degrees()).collect();
    let range =
        |v: &[f64]| [v.iter().cloned().fold(f64::MAX, f64::min), v.iter().cloned().fold(f64::MIN, f64::max)];
    let summary = Summary {
        out: args.out.clone(),
        overlay: overlay_path,
        seed: device_seed,
        poses: poses.len(),
        depth_range_m: range(&depths),
        tilt_range_deg: range(&tilts),
        detection: det.clone(),
        optimizer: format!("{optimizer:?}"),
        converged: report.converged,
        termination: report.termination.clone(),
        initial_rms_px: report.initial_rms_px,
        fit_s,
        render_s,
        plan_s,
        ir: cam_errors(CameraId::Ir),
        rgb: cam_errors(CameraId::Rgb),
        nominal_ir_max_fc_error_px: max_fc(&nominal.ir, &truth.rig.ir),
        nominal_rgb_max_fc_error_px: max_fc(&nominal.rgb, &truth.rig.rgb),
        t_ir_rgb_error: [a, b],
        target_mount_error: [c, d],
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("calibration written to {} (overlay {})", summary.out.display(), summary.overlay.display());
        println!(
            "{} poses ({} images), depth {:.2}-{:.2} m, tilt {:.0}-{:.0} deg; plan {:.1} s, render {:.1} s, fit {:.2} s ({}, {})",
            summary.poses,
            2 * summary.poses,
            summary.depth_range_m[0],
            summary.depth_range_m[1],
            summary.tilt_range_deg[0],
            summary.tilt_range_deg[1],
            plan_s,
            render_s,
            fit_s,
            summary.optimizer,
            summary.termination
        );
        for (name, d) in ["ir", "rgb"].iter().zip(&summary.detection) {
            println!(
                "{name}: detected {}/{} images, {}/{} corners, detector error rms {:.3} px max {:.3} px",
                d.detected,
                d.images,
                d.corners,
                d.visible_corners,
                d.corner_error_rms_px,
                d.corner_error_max_px
            );
        }
        for (name, e) in [("ir", &summary.ir), ("rgb", &summary.rgb)] {
            println!(
                "{name}: residual mean {:.3} px rms {:.3} px ({} rejected); error vs truth fx {:+.3} fy {:+.3} cx {:+.3} cy {:+.3} px, k1 {:+.4} k2 {:+.4}, mount {:.3} deg {:.2} mm",
                e.mean_residual_px, e.rms_residual_px, e.rejected_corners, e.fx_px, e.fy_px, e.cx_px, e.cy_px, e.k1, e.k2, e.mount_deg, e.mount_mm
            );
        }
        println!(
            "T_ir_rgb error {:.3} deg {:.2} mm; target mount error {:.3} deg {:.2} mm; nominal f/c error was up to {:.2} px (ir) / {:.2} px (rgb)",
            a, b, c, d, summary.nominal_ir_max_fc_error_px, summary.nominal_rgb_max_fc_error_px
        );
    }
    Ok(())
}
