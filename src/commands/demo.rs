//! `dsr demo`: the main job. Calibrates the Kinect (or reuses the cached calibration of this device), renders
//! a head sweep of the default scene, estimates the engine, funnel and oil bottle poses with SegICP (each
//! frame alone) and SegICP-DSR (the fused semantic map) through the calibrated cameras, and writes a
//! self-contained HTML report.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Isometry3;
use perception::fusion::io::{map_to_cloud, REGISTRATION_MIN_CONFIDENCE};
use perception::fusion::{FrameInput, Fusion, FusionParams, InitMode, SensorSetup};
use perception::registration::{pose_error, PoseError};
use perception::segmentation::CnnSegmenter;
use robots::kinect_device::DEFAULT_DEVICE_SEED;
use robots::sensor::{Frame, FrameTruth, PoseRecord};
use scenes::Scene;
use serde::Serialize;

use crate::pipeline::calibration::{
    cache_path, camera_belief, CalibrationOptions, CalibrationUsed, DEMO_VIEWS,
};
use crate::pipeline::capture::SimSession;
use crate::pipeline::estimate::{CalibrationSource, LabelSource, Method, ObjectEstimate, Perceiver};
use crate::pipeline::records::{mean_std, write_jsonl, PoseRecordLine};
use crate::pipeline::trial::{cap_grasp_trial, CapGraspTrial};
use crate::report::charts::histogram_svg;
use crate::report::HtmlReport;

/// Arguments of `dsr demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Builtin scene name or scene TOML path.
    #[arg(long, default_value = "oil_change")]
    pub scene: String,
    /// Frames in the head sweep.
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Seed (scene placement, sensor noise).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Which Kinect the robot carries: the true device is `robots::Kinect1Device::true_device(seed)`
    /// (perturbed intrinsics, distortion, `T_ir_rgb`, head mounting), as in `dsr calibrate --device-seed`.
    #[arg(long, default_value_t = DEFAULT_DEVICE_SEED)]
    pub device_seed: u64,
    /// Camera parameters perception uses: calibrated (the cached calibration of this device, made first if
    /// missing), nominal (uncalibrated) or oracle (the true device).
    #[arg(long, value_enum, default_value = "calibrated")]
    pub calibration: CalibrationArg,
    /// Calibration file of the device: read if present (it must name this device), else calibrated and
    /// written; default `<calibration-cache>/kinect1_device_<device-seed>.toml`.
    #[arg(long)]
    pub calibration_file: Option<PathBuf>,
    /// Directory of cached calibrations, one file per device seed.
    #[arg(long, default_value = "out/calibration")]
    pub calibration_cache: PathBuf,
    /// Arm poses of the calibration when one is made (each gives an RGB and an IR image).
    #[arg(long, default_value_t = DEMO_VIEWS)]
    pub calibration_views: usize,
    /// Calibrate again even if the calibration file exists (and overwrite it).
    #[arg(long)]
    pub recalibrate: bool,
    /// Labels perception uses: the segmentation CNN, or the simulator's label images (oracle).
    #[arg(long, value_enum, default_value = "cnn")]
    pub labels: LabelsArg,
    /// The segmentation model for `--labels cnn`.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/models/segnet.onnx"))]
    pub model: PathBuf,
    /// Output directory (report.html, results.jsonl).
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Skip the physical cap-grasp trials.
    #[arg(long)]
    pub no_trials: bool,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// `--calibration` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CalibrationArg {
    /// A calibration fitted from images of the target on the arm (cached per device).
    Calibrated,
    /// The device's nominal parameters.
    Nominal,
    /// The simulator's true device (oracle).
    Oracle,
}

/// `--labels` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum LabelsArg {
    /// The segmentation CNN.
    Cnn,
    /// The simulator's true label images (oracle).
    Oracle,
}

/// One row of the summary: an object and a method over the sweep.
#[derive(Debug, Serialize)]
pub struct SummaryRow {
    /// Object name.
    pub object: String,
    /// Method name.
    pub method: String,
    /// Frames with an estimate scored.
    pub frames: usize,
    /// Success rate (< 50 mm, < 15°), percent.
    pub success_percent: f64,
    /// Mean translation error over successes, mm.
    pub translation_mm_mean: f64,
    /// Its standard deviation, mm.
    pub translation_mm_std: f64,
    /// Mean rotation error over successes, degrees.
    pub rotation_deg_mean: f64,
    /// Its standard deviation, degrees.
    pub rotation_deg_std: f64,
    /// Mean registration time, ms.
    pub ms_mean: f64,
    /// Error of the last frame's estimate, mm / degrees.
    pub last_translation_mm: f64,
    /// Rotation error of the last frame's estimate, degrees.
    pub last_rotation_deg: f64,
}

/// What `dsr demo` prints with `--json`.
#[derive(Debug, Serialize)]
pub struct DemoSummary {
    /// Scene.
    pub scene: String,
    /// Seed.
    pub seed: u64,
    /// Frames rendered.
    pub frames: usize,
    /// Label source.
    pub labels: LabelSource,
    /// Device seed of the robot's Kinect.
    pub device_seed: u64,
    /// Calibration source.
    pub calibration: CalibrationSource,
    /// The calibration file used and whether it was reused, for `calibrated`.
    pub calibration_used: CalibrationUsed,
    /// Per object and method.
    pub rows: Vec<SummaryRow>,
    /// Physical cap grasps planned from each method's final engine estimate.
    pub trials: Vec<CapGraspTrial>,
    /// Report path.
    pub report: PathBuf,
    /// Total wall time, s.
    pub wall_s: f64,
}

/// Runs `dsr demo`.
pub fn run(args: &DemoArgs) -> anyhow::Result<()> {
    let summary = demo(args)?;
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!(
            "scene {} seed {} frames {}  labels: {:?}  calibration: {} (device {})",
            summary.scene,
            summary.seed,
            summary.frames,
            summary.labels,
            summary.calibration.name(),
            summary.device_seed
        );
        let used = &summary.calibration_used;
        if let (Some(path), Some(status)) = (&used.path, used.status) {
            let rms = used.rms_px.unwrap_or([f64::NAN; 2]);
            println!(
                "calibration {} ({:?}, {:.1} s; residual rms ir {:.3} px rgb {:.3} px)",
                path.display(),
                status,
                used.seconds,
                rms[0],
                rms[1]
            );
        }
        println!(
            "{:<11} {:<11} {:>6} {:>8} {:>16} {:>14} {:>8}",
            "object", "method", "frames", "success", "trans mm (σ)", "rot ° (σ)", "ms"
        );
        for r in &summary.rows {
            println!(
                "{:<11} {:<11} {:>6} {:>7.1}% {:>8.2} ({:>5.2}) {:>7.2} ({:>4.2}) {:>8.1}",
                r.object,
                r.method,
                r.frames,
                r.success_percent,
                r.translation_mm_mean,
                r.translation_mm_std,
                r.rotation_deg_mean,
                r.rotation_deg_std,
                r.ms_mean
            );
        }
        for t in &summary.trials {
            println!(
                "cap grasp from {:<11} {:<8} lift {:>6.1} mm  {}  ({:.1} s simulated, {:.1} s wall)",
                t.pose_source,
                if t.success { "SUCCESS" } else { "FAIL" },
                t.lift_mm,
                t.failure.as_deref().unwrap_or(""),
                t.sim_s,
                t.wall_s
            );
        }
        println!("report: {}  ({:.1} s)", summary.report.display(), summary.wall_s);
    }
    Ok(())
}

fn truth_pose(truth: &FrameTruth, object: &str) -> Option<Isometry3<f64>> {
    truth.objects.iter().find(|o| o.name == object).map(|o| o.t_world_object)
}

fn record(
    args: &DemoArgs,
    scene: &str,
    frame: u64,
    method: Method,
    perceiver: &Perceiver,
    est: &ObjectEstimate,
    truth: Option<&Isometry3<f64>>,
) -> PoseRecordLine {
    let symmetry = perceiver
        .models
        .iter()
        .find(|m| m.name == est.object)
        .map(|m| m.symmetry)
        .unwrap_or(perception::registration::Symmetry::None);
    let error: Option<PoseError> = match (&est.t_world_object, truth) {
        (Ok(t), Some(t_true)) => Some(pose_error(t, t_true, &symmetry)),
        _ => None,
    };
    PoseRecordLine {
        experiment: "demo".into(),
        scene: scene.into(),
        seed: args.seed,
        frame,
        object: est.object.clone(),
        method,
        labels: perceiver.labels,
        calibration: perceiver.calibration,
        estimate: est.t_world_object.as_ref().ok().map(PoseRecord::from),
        failure: est.t_world_object.as_ref().err().cloned(),
        success: error.map(|e| e.success()).unwrap_or(false),
        error,
        metric: est.estimate.as_ref().map(|e| e.metric),
        crop_points: est.crop_points,
        ms: est.ms,
        version: env!("CARGO_PKG_VERSION").into(),
    }
}

fn png_bytes(img: &image::DynamicImage) -> anyhow::Result<Vec<u8>> {
    let mut buf = Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png)?;
    Ok(buf.into_inner())
}

/// Depth (mm) as a grey image, near = bright, invalid = black.
fn depth_preview(frame: &Frame) -> image::DynamicImage {
    let d = &frame.depth_mm;
    let img = image::GrayImage::from_fn(d.width(), d.height(), |u, v| {
        let z = d.get_pixel(u, v)[0];
        if z == 0 {
            image::Luma([0])
        } else {
            image::Luma([(255.0 - ((z as f64 - 500.0) / 2000.0 * 235.0).clamp(0.0, 235.0)) as u8])
        }
    });
    image::DynamicImage::ImageLuma8(img)
}

/// RGB with the label image blended over it (one colour per class).
fn label_overlay(frame: &Frame, labels: &image::GrayImage) -> image::DynamicImage {
    const COLORS: [[u8; 3]; 6] =
        [[0, 0, 0], [230, 60, 40], [40, 200, 60], [50, 90, 230], [240, 200, 30], [200, 60, 200]];
    let img = image::RgbImage::from_fn(frame.rgb.width(), frame.rgb.height(), |u, v| {
        let p = frame.rgb.get_pixel(u, v).0;
        let l = labels.get_pixel(u, v)[0] as usize;
        if l == 0 || l >= COLORS.len() {
            image::Rgb(p)
        } else {
            let c = COLORS[l];
            image::Rgb([0, 1, 2].map(|k| ((p[k] as u16 + c[k] as u16) / 2) as u8))
        }
    });
    image::DynamicImage::ImageRgb8(img)
}

/// Renders the demo and returns the summary.
pub fn demo(args: &DemoArgs) -> anyhow::Result<DemoSummary> {
    let t_start = Instant::now();
    anyhow::ensure!(args.frames > 0, "--frames must be at least 1");
    let scene = Scene::resolve(&args.scene).with_context(|| format!("loading scene {}", args.scene))?;
    let mut session = SimSession::with_device(&scene, args.seed, args.device_seed, true)?;
    let source = match args.calibration {
        CalibrationArg::Calibrated => CalibrationSource::Calibrated,
        CalibrationArg::Nominal => CalibrationSource::Nominal,
        CalibrationArg::Oracle => CalibrationSource::Oracle,
    };
    let calibration_file = args
        .calibration_file
        .clone()
        .unwrap_or_else(|| cache_path(&args.calibration_cache, args.device_seed));
    let calib_opts = CalibrationOptions { views: args.calibration_views, ..CalibrationOptions::default() };
    // Perception gets the calibrated (or nominal) parameters; the true device only in the named oracle mode.
    let (camera, calibration_used) = camera_belief(
        source,
        &session.sys,
        &session.device,
        args.device_seed,
        &calibration_file,
        &calib_opts,
        args.recalibrate,
    )?;
    let calibration = camera.source;
    tracing::info!(scene = %scene.name, frames = args.frames, seed = args.seed, ?calibration, "demo: building object models");
    let (label_source, mut cnn) = match args.labels {
        LabelsArg::Oracle => (LabelSource::Oracle, None),
        LabelsArg::Cnn => (
            LabelSource::Cnn,
            Some(
                CnnSegmenter::load(&args.model)
                    .with_context(|| format!("loading the segmentation model {}", args.model.display()))?,
            ),
        ),
    };
    let perceiver = Perceiver::with_camera(&camera, label_source, session.inst.robot.t_world_base)?;
    let head = session.head_poses();
    let bar = if args.json { ProgressBar::hidden() } else { ProgressBar::new(args.frames as u64) };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames {elapsed} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut records = Vec::new();
    let mut previous: Vec<Option<Isometry3<f64>>> = vec![None; perceiver.models.len()];
    let mut previous_dsr: Vec<Option<Isometry3<f64>>> = vec![None; perceiver.models.len()];
    // The head kinematics give each frame's camera pose prior; tracking refines it against the map.
    // A 30-frame sweep sees each object in fewer frames than a 30 Hz stream would, so a surfel counts as
    // stable after about 4 observations instead of ElasticFusion's 10.
    let fusion_params =
        FusionParams { init: InitMode::PriorMotion, confidence_threshold: 4.0, ..FusionParams::default() };
    let mut fusion = Fusion::new(&SensorSetup::kinect(&perceiver.rig), fusion_params.clone())?;
    let mut surfels = 0usize;
    let mut first_frame: Option<(Frame, FrameTruth, Option<image::GrayImage>)> = None;
    for i in 0..args.frames {
        let (pan, tilt) = head[i % head.len()];
        let (frame, truth) = session.capture(i as u64, pan, tilt);
        // Labels from the CNN, or the simulator's label image (an oracle, reported as such in every record).
        let cnn_labels = match cnn.as_mut() {
            Some(seg) => Some(seg.segment_rgb(&frame.rgb).with_context(|| format!("segmenting frame {i}"))?),
            None => None,
        };
        let labels = cnn_labels.as_ref().unwrap_or(&truth.labels_rgb);
        let estimates = perceiver.single_frame(&frame, labels, &previous)?;
        for (k, est) in estimates.iter().enumerate() {
            previous[k] = est.t_world_object.as_ref().ok().copied();
            let t_true = truth_pose(&truth, &est.object);
            records.push(record(
                args,
                &scene.name,
                i as u64,
                Method::SegIcp,
                &perceiver,
                est,
                t_true.as_ref(),
            ));
        }

        // SegICP-DSR: fuse the frame, then register on the map fused so far.
        let t_world_ir_prior = perceiver.t_world_ir(&frame.joints)?;
        if i == 0 {
            fusion.set_initial_pose(t_world_ir_prior);
        }
        let report = fusion.process(&FrameInput {
            index: frame.index,
            time_s: frame.time_s,
            depth: &frame.depth_mm,
            depth_scale_m: 0.001,
            rgb: Some(&frame.rgb),
            labels: Some(labels),
            t_world_prior: Some(t_world_ir_prior),
        })?;
        surfels = report.surfels;
        // Young maps have few confident surfels: ramp the confidence gate up to ElasticFusion's threshold.
        let min_conf = REGISTRATION_MIN_CONFIDENCE;
        let camera_origin = report.t_world_camera * nalgebra::Point3::origin();
        let map_cloud = map_to_cloud(fusion.map(), min_conf, None, camera_origin);
        for (k, est) in perceiver.fused(&map_cloud, &previous_dsr).iter().enumerate() {
            previous_dsr[k] = est.t_world_object.as_ref().ok().copied();
            let t_true = truth_pose(&truth, &est.object);
            records.push(record(
                args,
                &scene.name,
                i as u64,
                Method::SegIcpDsr,
                &perceiver,
                est,
                t_true.as_ref(),
            ));
        }
        if first_frame.is_none() {
            first_frame = Some((frame, truth, cnn_labels));
        }
        bar.inc(1);
    }
    bar.finish_and_clear();

    let mut trials = Vec::new();
    if !args.no_trials {
        for (method, estimates) in [(Method::SegIcp, &previous), (Method::SegIcpDsr, &previous_dsr)] {
            // The engine is the first tracked object; its last estimate drives the plan.
            match estimates.first().copied().flatten() {
                Some(t_world_engine) => {
                    tracing::info!(method = method.name(), "cap grasp trial in physics");
                    trials.push(cap_grasp_trial(&session.inst, &t_world_engine, method.name())?);
                }
                None => trials.push(CapGraspTrial {
                    pose_source: method.name().into(),
                    planned: false,
                    success: false,
                    failure: Some("no engine estimate".into()),
                    lift_mm: 0.0,
                    sim_s: 0.0,
                    wall_s: 0.0,
                }),
            }
        }
    }
    let rows = summarize(&records);
    let report_path = args.out.join("report.html");
    write_jsonl(&args.out.join("results.jsonl"), &records)?;
    let mut report = HtmlReport::new(&format!("SegICP-DSR demo: {} (seed {})", scene.name, args.seed));
    report.paragraph(&format!(
        "{} frames of a head sweep; labels: {:?}; calibration: {} (device seed {}{}). Errors are against the \
         simulator's truth (symmetry-aware for the funnel and the oil bottle).",
        args.frames,
        perceiver.labels,
        perceiver.calibration.name(),
        args.device_seed,
        match (&calibration_used.path, calibration_used.status) {
            (Some(p), Some(st)) => format!(", file {} ({st:?})", p.display()),
            _ => String::new(),
        }
    ));
    report.paragraph(&format!(
        "Fusion: tracking {} with head-kinematics priors; {} surfels in the final map.",
        fusion_params.mode.name(),
        surfels
    ));
    if let Some((frame, truth, cnn_labels)) = &first_frame {
        report.heading("Frame 0");
        report.begin_row();
        report.png(&png_bytes(&image::DynamicImage::ImageRgb8(frame.rgb.clone()))?, "RGB camera");
        report.png(&png_bytes(&depth_preview(frame))?, "depth (IR camera), black = invalid");
        report.png(&png_bytes(&label_overlay(frame, &truth.labels_rgb))?, "true labels (simulator)");
        if let Some(predicted) = cnn_labels {
            report.png(&png_bytes(&label_overlay(frame, predicted))?, "CNN labels (used)");
        }
        report.end_row();
    }
    report.heading("Pose errors");
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                r.object.clone(),
                r.method.clone(),
                r.frames.to_string(),
                format!("{:.1}%", r.success_percent),
                format!("{:.2} ({:.2})", r.translation_mm_mean, r.translation_mm_std),
                format!("{:.2} ({:.2})", r.rotation_deg_mean, r.rotation_deg_std),
                format!("{:.1}", r.ms_mean),
            ]
        })
        .collect();
    report.table(&["object", "method", "frames", "success", "trans mm (σ)", "rot ° (σ)", "ms"], &table);
    let by_method = |m: Method| -> Vec<f64> {
        records.iter().filter(|r| r.method == m).filter_map(|r| r.error.map(|e| e.translation_mm)).collect()
    };
    let (a, b) = (by_method(Method::SegIcp), by_method(Method::SegIcpDsr));
    let svg = histogram_svg("translation error", "mm", &[("SegICP", &a), ("SegICP-DSR", &b)], 20)?;
    report.svg(&svg, "translation error over all frames and objects");
    if !trials.is_empty() {
        report.heading("Cap grasp in physics (rapier), planned from each method's last engine estimate");
        let rows: Vec<Vec<String>> = trials
            .iter()
            .map(|t| {
                vec![
                    t.pose_source.clone(),
                    if t.success { "success".into() } else { "failure".into() },
                    t.failure.clone().unwrap_or_default(),
                    format!("{:.1}", t.lift_mm),
                    format!("{:.1}", t.sim_s),
                ]
            })
            .collect();
        report.table(&["plan from", "outcome", "failure mode", "cap lift mm", "simulated s"], &rows);
    }
    report.write(&report_path)?;
    Ok(DemoSummary {
        scene: scene.name.clone(),
        seed: args.seed,
        frames: args.frames,
        labels: perceiver.labels,
        device_seed: args.device_seed,
        calibration: perceiver.calibration,
        calibration_used,
        rows,
        trials,
        report: report_path,
        wall_s: t_start.elapsed().as_secs_f64(),
    })
}

/// Aggregates records per (object, method), in record order.
pub fn summarize(records: &[PoseRecordLine]) -> Vec<SummaryRow> {
    let mut groups: BTreeMap<(String, String), Vec<&PoseRecordLine>> = BTreeMap::new();
    for r in records {
        groups.entry((r.object.clone(), r.method.name().to_string())).or_default().push(r);
    }
    groups
        .into_iter()
        .map(|((object, method), rs)| {
            let ok: Vec<&PoseError> =
                rs.iter().filter(|r| r.success).filter_map(|r| r.error.as_ref()).collect();
            let (tm, ts) = mean_std(&ok.iter().map(|e| e.translation_mm).collect::<Vec<_>>());
            let (rm, rsd) = mean_std(&ok.iter().map(|e| e.rotation_deg).collect::<Vec<_>>());
            let (msm, _) = mean_std(&rs.iter().map(|r| r.ms).collect::<Vec<_>>());
            let last = rs.last().and_then(|r| r.error);
            SummaryRow {
                object,
                method,
                frames: rs.len(),
                success_percent: 100.0 * ok.len() as f64 / rs.len().max(1) as f64,
                translation_mm_mean: tm,
                translation_mm_std: ts,
                rotation_deg_mean: rm,
                rotation_deg_std: rsd,
                ms_mean: msm,
                last_translation_mm: last.map(|e| e.translation_mm).unwrap_or(f64::NAN),
                last_rotation_deg: last.map(|e| e.rotation_deg).unwrap_or(f64::NAN),
            }
        })
        .collect()
}
