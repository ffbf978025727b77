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
use nalgebra::{Isometry3, Point3, Vector3};
use perception::cloud::PointCloud;
use perception::registration::{pose_error, PoseError};
use perception::segmentation::CnnSegmenter;
use robots::kinect_device::DEFAULT_DEVICE_SEED;
use robots::sensor::{Frame, FrameTruth, PoseRecord};
use scenes::{ObjectClass, Scene};
use serde::Serialize;

use crate::pipeline::calibration::{
    cache_path, camera_belief, CalibrationOptions, CalibrationUsed, DEMO_VIEWS,
};
use crate::pipeline::capture::SimSession;
use crate::pipeline::estimate::{CalibrationSource, LabelSource, Method, ObjectEstimate, Perceiver};
use crate::pipeline::records::{mean_std, write_jsonl, PoseRecordLine};
use crate::pipeline::sweep::{sweep_fusion_params, FrameRequest, Schedule, StageTimes, Sweep};
use crate::pipeline::trial::{cap_grasp_trial, funnel_insertion_trial, CapGraspTrial, FunnelInsertionTrial};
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
    /// Skip the physical trials (cap grasps and funnel insertions).
    #[arg(long)]
    pub no_trials: bool,
    /// Run each frame's stages one after another (capture, label, SegICP, fuse, SegICP-DSR) instead of
    /// pipelined (the next frame's capture and CNN beside this frame's SegICP, fusion and SegICP-DSR); the
    /// estimates and records are the same either way, bit for bit, only the timings differ.
    #[arg(long)]
    pub sequential: bool,
    /// Register with the upright prior (the objects stand on the table: heading and position fitted, 4 DoF
    /// about the world's up); off: SegICP as published, 6 DoF.
    #[arg(long)]
    pub upright: bool,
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
    /// Registration with the upright prior (`--upright`).
    pub upright: bool,
    /// The calibration file used and whether it was reused, for `calibrated`.
    pub calibration_used: CalibrationUsed,
    /// Per object and method.
    pub rows: Vec<SummaryRow>,
    /// Physical cap grasps planned from each method's final engine estimate, then from the true pose (the
    /// oracle ceiling, `truth (oracle)`).
    pub trials: Vec<CapGraspTrial>,
    /// Physical funnel insertions (cap out, funnel in the hand) planned from the same three engine poses.
    pub insertions: Vec<FunnelInsertionTrial>,
    /// How the sweep's stages ran: `pipelined` (default) or `sequential` (`--sequential`).
    pub schedule: Schedule,
    /// Mean stage times per frame, ms. Pipelined, the stages overlap (see [`StageTimes`]).
    pub stage_ms: StageTimes,
    /// 1000 / the mean of segment + fuse + map registration per frame, Hz: the SegICP-DSR stages' own time
    /// (rendering excluded: it is the simulator's cost). Sequential, that is the perception loop's rate; the
    /// paper's bar is 10 Hz. Pipelined, these stages ran beside others and shared the cores with them, so it
    /// is not the loop's rate: see `sweep_hz`.
    pub dsr_loop_hz: f64,
    /// Frames / the sweep's wall time (every stage: render, CNN, SegICP, fusion, SegICP-DSR), Hz: the sweep's
    /// measured throughput in either schedule.
    pub sweep_hz: f64,
    /// Surfels in the final map.
    pub surfels: usize,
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
                "cap grasp from {:<15} {:<8} lift {:>6.1} mm  {}  ({:.1} s simulated, {:.1} s wall)",
                t.pose_source,
                if t.success { "SUCCESS" } else { "FAIL" },
                t.lift_mm,
                t.failure.as_deref().unwrap_or(""),
                t.sim_s,
                t.wall_s
            );
        }
        for t in &summary.insertions {
            println!(
                "funnel insertion from {:<15} {:<8} tip {:>5.1} mm deep, {:>4.1} mm off axis  {}  ({:.1} s simulated, \
                 {:.1} s wall)",
                t.pose_source,
                if t.success { "SUCCESS" } else { "FAIL" },
                t.tip_depth_mm,
                t.tip_radial_mm,
                t.failure.as_deref().unwrap_or(""),
                t.sim_s,
                t.wall_s
            );
        }
        let st = &summary.stage_ms;
        println!(
            "per frame (ms): render {:.0}, segment {:.0}, SegICP {:.0}, fuse {:.0}, SegICP-DSR {:.0}; SegICP-DSR \
             stages {:.1} Hz (bar 10 Hz); {} sweep {:.1} ms/frame = {:.1} Hz{}; {} surfels",
            st.render_ms,
            st.segment_ms,
            st.single_ms,
            st.fuse_ms,
            st.fused_ms,
            summary.dsr_loop_hz,
            summary.schedule.name(),
            st.frame_ms,
            summary.sweep_hz,
            match summary.schedule {
                Schedule::Pipelined => " (stages overlap)",
                Schedule::Sequential => "",
            },
            summary.surfels
        );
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
    let img = image::RgbImage::from_fn(frame.rgb.width(), frame.rgb.height(), |u, v| {
        let p = frame.rgb.get_pixel(u, v).0;
        let l = labels.get_pixel(u, v)[0] as usize;
        if l == 0 || l >= LABEL_COLORS.len() {
            image::Rgb(p)
        } else {
            let c = LABEL_COLORS[l];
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
    let mut perceiver = Perceiver::with_camera(&camera, label_source, session.inst.robot.t_world_base)?;
    perceiver.upright = args.upright;
    let head = session.head_poses();
    let bar = if args.json { ProgressBar::hidden() } else { ProgressBar::new(args.frames as u64) };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames {elapsed} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    // The same loop as the experiments (`pipeline::sweep`): capture, label, SegICP on the frame, fuse (head
    // kinematics as the tracking prior), SegICP-DSR on the map fused so far; pipelined unless --sequential.
    let fusion_params = sweep_fusion_params();
    let schedule = Schedule::from_sequential_flag(args.sequential);
    let mut sweep = Sweep::new(&perceiver, fusion_params.clone(), schedule)?;
    let mut records = Vec::new();
    let mut times: Vec<StageTimes> = Vec::new();
    let mut shown: Vec<(u64, Frame, FrameTruth, Option<image::GrayImage>)> = Vec::new();
    let show = shown_frames(args.frames);
    let plan = FrameRequest::plan(&head, 0, args.frames);
    for i in 0..args.frames {
        let f = sweep.step(&mut session, &perceiver, cnn.as_mut(), &plan, i)?;
        for (method, estimates) in [(Method::SegIcp, &f.single), (Method::SegIcpDsr, &f.fused)] {
            for est in estimates {
                let t_true = truth_pose(&f.truth, &est.object);
                records.push(record(args, &scene.name, i as u64, method, &perceiver, est, t_true.as_ref()));
            }
        }
        times.push(f.times);
        if show.contains(&i) {
            shown.push((i as u64, f.frame, f.truth, f.cnn_labels));
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let surfels = sweep.surfels();
    let map_cloud = sweep.map_cloud();
    let stage_ms = mean_times(&times);
    let loop_ms = stage_ms.segment_ms + stage_ms.fuse_ms + stage_ms.fused_ms;
    let dsr_loop_hz = if loop_ms > 0.0 { 1e3 / loop_ms } else { f64::NAN };
    let sweep_hz = if stage_ms.frame_ms > 0.0 { 1e3 / stage_ms.frame_ms } else { f64::NAN };

    // The engine is the first tracked object; each method's last estimate drives the plans, then the true pose
    // (the oracle ceiling: what planning and control achieve with perfect perception).
    let engine_index = perceiver.models.iter().position(|m| m.class == ObjectClass::Engine);
    let t_true_engine = session.inst.first_of_class(ObjectClass::Engine).map(|o| o.t_world_object);
    let last = |v: &[Option<Isometry3<f64>>]| engine_index.and_then(|k| v[k]);
    let sources: [(&str, Option<Isometry3<f64>>); 3] = [
        (Method::SegIcp.name(), last(sweep.last_single())),
        (Method::SegIcpDsr.name(), last(sweep.last_fused())),
        (ORACLE_SOURCE, t_true_engine),
    ];
    let mut trials = Vec::new();
    let mut insertions = Vec::new();
    let has_funnel = session.inst.first_of_class(ObjectClass::Funnel).is_some();
    if !args.no_trials {
        for (source, pose) in &sources {
            let Some(t_world_engine) = pose else {
                trials.push(CapGraspTrial {
                    pose_source: source.to_string(),
                    planned: false,
                    success: false,
                    failure: Some("no engine estimate".into()),
                    lift_mm: 0.0,
                    sim_s: 0.0,
                    wall_s: 0.0,
                });
                continue;
            };
            tracing::info!(source, "cap grasp trial in physics");
            trials.push(cap_grasp_trial(&session.inst, t_world_engine, source)?);
            if has_funnel {
                tracing::info!(source, "funnel insertion trial in physics");
                insertions.push(funnel_insertion_trial(&session.inst, t_world_engine, source)?);
            }
        }
        if !has_funnel {
            tracing::warn!(scene = %scene.name, "the scene has no funnel: no insertion trials");
        }
    }
    let rows = summarize(&records);
    let report_path = args.out.join("report.html");
    write_jsonl(&args.out.join("results.jsonl"), &records)?;
    let mut report = HtmlReport::new(&format!("SegICP-DSR demo: {} (seed {})", scene.name, args.seed));
    report.paragraph(&format!(
        "{} frames of a head sweep; labels: {}; calibration: {} (device seed {}{}). Rendering and sensor noise are \
         simulated; fusion, registration, planning and control are real; trials run in rapier on the true scene. \
         Errors are against the simulator's truth (symmetry-aware for the funnel and the oil bottle).",
        args.frames,
        match perceiver.labels {
            LabelSource::Cnn => "the CNN (real)",
            LabelSource::Oracle => "ORACLE (the simulator's label images)",
        },
        match perceiver.calibration {
            CalibrationSource::Calibrated => "calibrated (real)",
            CalibrationSource::Nominal => "nominal (uncalibrated)",
            CalibrationSource::Oracle => "ORACLE (the true device)",
        },
        args.device_seed,
        match (&calibration_used.path, calibration_used.status) {
            (Some(p), Some(st)) => format!(", file {} ({st:?})", p.display()),
            _ => String::new(),
        }
    ));
    report.paragraph(crate::experiments::lines::registration_text(args.upright));
    report.paragraph(&format!(
        "Fusion: tracking {} with head-kinematics priors; {} surfels in the final map.",
        fusion_params.mode.name(),
        surfels
    ));
    report.heading("Frames");
    for (index, frame, truth, cnn_labels) in &shown {
        report.begin_row();
        report.png(
            &png_bytes(&image::DynamicImage::ImageRgb8(frame.rgb.clone()))?,
            &format!("frame {index}: RGB"),
        );
        report
            .png(&png_bytes(&depth_preview(frame))?, &format!("frame {index}: depth (IR), black = invalid"));
        report.png(
            &png_bytes(&label_overlay(frame, &truth.labels_rgb))?,
            &format!("frame {index}: true labels"),
        );
        if let Some(predicted) = cnn_labels {
            report.png(
                &png_bytes(&label_overlay(frame, predicted))?,
                &format!("frame {index}: CNN labels (used)"),
            );
        }
        report.end_row();
    }
    report.heading("Fused labelled map");
    let marks = map_marks(&perceiver, sweep.last_fused(), &session.inst);
    report.begin_row();
    for view in [CloudView::Top, CloudView::Front] {
        let img = cloud_picture(&map_cloud, view, &marks);
        report.png(
            &png_bytes(&image::DynamicImage::ImageRgb8(img))?,
            &format!("{} view of the {} confident surfels", view.name(), map_cloud.points.len()),
        );
    }
    report.end_row();
    report.paragraph(
        "Surfel colours are the fused labels: engine red, funnel green, oil bottle blue, cap yellow, robot magenta, \
         background grey (shaded by the surfel normal). Black +: true object origins; white ○: the SegICP-DSR \
         estimates after the last frame.",
    );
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
                format!("{:.2} / {:.2}", r.last_translation_mm, r.last_rotation_deg),
                format!("{:.1}", r.ms_mean),
            ]
        })
        .collect();
    report.table(
        &["object", "method", "frames", "success", "trans mm (σ)", "rot ° (σ)", "last frame mm / °", "ms"],
        &table,
    );
    report.paragraph("Success: < 50 mm and < 15°; means and σ over successes.");
    let by_method = |m: Method| -> Vec<f64> {
        records.iter().filter(|r| r.method == m).filter_map(|r| r.error.map(|e| e.translation_mm)).collect()
    };
    let (a, b) = (by_method(Method::SegIcp), by_method(Method::SegIcpDsr));
    let svg = histogram_svg("translation error", "mm", &[("SegICP", &a), ("SegICP-DSR", &b)], 20)?;
    report.svg(&svg, "translation error over all frames and objects");
    if !args.no_trials {
        let engine_error = |pose: &Option<Isometry3<f64>>| -> String {
            match (pose, &t_true_engine) {
                (Some(e), Some(t)) => {
                    let err = pose_error(e, t, &perception::registration::Symmetry::None);
                    format!("{:.2} / {:.2}", err.translation_mm, err.rotation_deg)
                }
                _ => "–".into(),
            }
        };
        let errors: BTreeMap<&str, String> = sources.iter().map(|(s, p)| (*s, engine_error(p))).collect();
        let err_of = |s: &str| errors.get(s).cloned().unwrap_or_default();
        report.heading("Cap grasp in physics (rapier), planned from each engine pose");
        let rows: Vec<Vec<String>> = trials
            .iter()
            .map(|t| {
                vec![
                    t.pose_source.clone(),
                    err_of(&t.pose_source),
                    if t.success { "success".into() } else { "failure".into() },
                    t.failure.clone().unwrap_or_default(),
                    format!("{:.1}", t.lift_mm),
                    format!("{:.1}", t.sim_s),
                    format!("{:.1}", t.wall_s),
                ]
            })
            .collect();
        report.table(
            &[
                "plan from",
                "engine error mm / °",
                "outcome",
                "failure mode",
                "cap lift mm",
                "simulated s",
                "wall s",
            ],
            &rows,
        );
        if !insertions.is_empty() {
            report.heading("Funnel insertion in physics (rapier; cap out, funnel in the hand)");
            let rows: Vec<Vec<String>> = insertions
                .iter()
                .map(|t| {
                    vec![
                        t.pose_source.clone(),
                        err_of(&t.pose_source),
                        if t.success { "success".into() } else { "failure".into() },
                        t.failure.clone().unwrap_or_default(),
                        format!("{:.1}", t.tip_depth_mm),
                        format!("{:.2}", t.tip_radial_mm),
                        format!("{:.2}", t.engine_shift_mm),
                        format!("{:.1}", t.peak_funnel_engine_force_n),
                        format!("{:.1}", t.sim_s),
                        format!("{:.1}", t.wall_s),
                    ]
                })
                .collect();
            report.table(
                &[
                    "plan from",
                    "engine error mm / °",
                    "outcome",
                    "failure mode",
                    "tip depth mm",
                    "tip off axis mm",
                    "engine moved mm",
                    "peak funnel–engine N",
                    "simulated s",
                    "wall s",
                ],
                &rows,
            );
            report.paragraph(
                "Success: the funnel tip at least 21 mm below the port rim and inside the bore, the engine moved \
                 < 2 mm and < 1°. The true-pose row is the oracle ceiling.",
            );
        }
    }
    report.heading("Timing");
    report.table(
        &[
            "render",
            "segment",
            "SegICP (all objects)",
            "fuse",
            "SegICP-DSR (all objects)",
            "SegICP-DSR stages Hz",
            "frame (sweep wall / frames)",
            "sweep Hz",
        ],
        &[vec![
            format!("{:.0}", stage_ms.render_ms),
            format!("{:.0}", stage_ms.segment_ms),
            format!("{:.0}", stage_ms.single_ms),
            format!("{:.0}", stage_ms.fuse_ms),
            format!("{:.0}", stage_ms.fused_ms),
            format!("{dsr_loop_hz:.1}"),
            format!("{:.0}", stage_ms.frame_ms),
            format!("{sweep_hz:.1}"),
        ]],
    );
    report.paragraph(&format!(
        "Mean ms per frame on this machine (shared; {} rayon threads), {} sweep. SegICP-DSR stages Hz is 1000 / \
         (segment + fuse + registration on the map); rendering is the simulator's cost. {} The paper's bar is \
         10 Hz; `dsr bench pipeline` times each stage of a sequential sweep beside a pipelined one. Total wall \
         time {:.1} s.",
        rayon::current_num_threads(),
        schedule.name(),
        match schedule {
            Schedule::Pipelined => {
                "Pipelined, the next frame's capture and segmentation ran beside this frame's SegICP, fusion and \
                 SegICP-DSR: the stages overlap and slow each other, so their sum is more than the frame's share \
                 of the sweep's wall time, and the sweep's rate (sweep Hz, every stage included) is the loop's \
                 measured throughput."
            }
            Schedule::Sequential => {
                "Sequential: each frame's stages ran one after another, so they add up to the frame's wall time."
            }
        },
        t_start.elapsed().as_secs_f64()
    ));
    report.write(&report_path)?;
    Ok(DemoSummary {
        scene: scene.name.clone(),
        seed: args.seed,
        frames: args.frames,
        labels: perceiver.labels,
        device_seed: args.device_seed,
        calibration: perceiver.calibration,
        upright: perceiver.upright,
        calibration_used,
        rows,
        trials,
        insertions,
        schedule,
        stage_ms,
        dsr_loop_hz,
        sweep_hz,
        surfels,
        report: report_path,
        wall_s: t_start.elapsed().as_secs_f64(),
    })
}

/// The name of the true-pose (oracle) source in trial outputs.
const ORACLE_SOURCE: &str = "truth (oracle)";

/// Frames shown in the report: the first, the middle and the last.
fn shown_frames(frames: usize) -> Vec<usize> {
    let mut v = vec![0, frames / 2, frames.saturating_sub(1)];
    v.dedup();
    v
}

/// Mean of each stage over frames, ms.
fn mean_times(times: &[StageTimes]) -> StageTimes {
    let n = times.len().max(1) as f64;
    let sum = |f: fn(&StageTimes) -> f64| times.iter().map(f).sum::<f64>() / n;
    StageTimes {
        render_ms: sum(|t| t.render_ms),
        segment_ms: sum(|t| t.segment_ms),
        single_ms: sum(|t| t.single_ms),
        points_ms: sum(|t| t.points_ms),
        fuse_ms: sum(|t| t.fuse_ms),
        fused_ms: sum(|t| t.fused_ms),
        extract_ms: sum(|t| t.extract_ms),
        frame_ms: sum(|t| t.frame_ms),
    }
}

/// Label colours shared by the overlays and the map picture (index = label id; 0 background).
const LABEL_COLORS: [[u8; 3]; 6] =
    [[0, 0, 0], [230, 60, 40], [40, 200, 60], [50, 90, 230], [240, 200, 30], [200, 60, 200]];

/// How the map picture looks at the world.
#[derive(Clone, Copy, Debug)]
enum CloudView {
    /// From above, looking down −z; image right = −y, image up = +x (away from the robot).
    Top,
    /// From the robot's side, looking along +x; image right = −y, image up = +z.
    Front,
}

impl CloudView {
    fn name(self) -> &'static str {
        match self {
            CloudView::Top => "top",
            CloudView::Front => "front",
        }
    }

    /// (image right, image up, towards the viewer) for a world point.
    fn project(self, p: &Point3<f64>) -> (f64, f64, f64) {
        match self {
            CloudView::Top => (-p.y, p.x, p.z),
            CloudView::Front => (-p.y, p.z, -p.x),
        }
    }

    /// Unit vector from the scene towards the viewer, world frame.
    fn towards_viewer(self) -> Vector3<f64> {
        match self {
            CloudView::Top => Vector3::z(),
            CloudView::Front => -Vector3::x(),
        }
    }
}

/// Marks drawn on the map picture: (world point, true origin?) for each tracked object.
fn map_marks(
    perceiver: &Perceiver,
    fused: &[Option<Isometry3<f64>>],
    inst: &scenes::SceneInstance,
) -> Vec<(Point3<f64>, bool)> {
    let mut marks = Vec::new();
    for (k, model) in perceiver.models.iter().enumerate() {
        if let Some(o) = inst.first_of_class(model.class) {
            marks.push((o.t_world_object * Point3::origin(), true));
        }
        if let Some(Some(e)) = fused.get(k) {
            marks.push((e * Point3::origin(), false));
        }
    }
    marks
}

/// 5th and 95th percentiles of `v`, widened by a margin (a robust extent for the picture).
fn extent(mut v: Vec<f64>) -> (f64, f64) {
    if v.is_empty() {
        return (-1.0, 1.0);
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let lo = v[v.len() * 5 / 100];
    let hi = v[(v.len() * 95 / 100).min(v.len() - 1)];
    let margin = 0.1 * (hi - lo).max(0.05);
    (lo - margin, hi + margin)
}

/// An orthographic picture of the labelled map (z-buffered 2-px splats shaded by the normal) with `marks`.
fn cloud_picture(cloud: &PointCloud, view: CloudView, marks: &[(Point3<f64>, bool)]) -> image::RgbImage {
    const W: u32 = 560;
    const H: u32 = 420;
    let projected: Vec<(f64, f64, f64)> = cloud.points.iter().map(|p| view.project(p)).collect();
    let (u0, u1) = extent(projected.iter().map(|p| p.0).collect());
    let (v0, v1) = extent(projected.iter().map(|p| p.1).collect());
    let scale = ((W as f64 - 1.0) / (u1 - u0)).min((H as f64 - 1.0) / (v1 - v0));
    let (cu, cv) = ((u0 + u1) / 2.0, (v0 + v1) / 2.0);
    let to_px = |u: f64, v: f64| -> (i64, i64) {
        (
            (W as f64 / 2.0 + (u - cu) * scale).round() as i64,
            (H as f64 / 2.0 - (v - cv) * scale).round() as i64,
        )
    };
    let mut img = image::RgbImage::from_pixel(W, H, image::Rgb([255, 255, 255]));
    let mut depth = vec![f64::NEG_INFINITY; (W * H) as usize];
    let towards = view.towards_viewer();
    for (i, &(u, v, d)) in projected.iter().enumerate() {
        let label = cloud.labels.as_ref().map_or(0, |l| l[i]) as usize;
        let base =
            if label == 0 || label >= LABEL_COLORS.len() { [150, 150, 150] } else { LABEL_COLORS[label] };
        let shade = cloud.normals.as_ref().map_or(1.0, |n| 0.35 + 0.65 * n[i].dot(&towards).abs());
        let colour = image::Rgb(base.map(|c| (c as f64 * shade) as u8));
        let (x, y) = to_px(u, v);
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let (px, py) = (x + dx, y + dy);
            if px < 0 || py < 0 || px >= W as i64 || py >= H as i64 {
                continue;
            }
            let k = (py as u32 * W + px as u32) as usize;
            if d > depth[k] {
                depth[k] = d;
                img.put_pixel(px as u32, py as u32, colour);
            }
        }
    }
    let mut put = |x: i64, y: i64, c: [u8; 3]| {
        if x >= 0 && y >= 0 && x < W as i64 && y < H as i64 {
            img.put_pixel(x as u32, y as u32, image::Rgb(c));
        }
    };
    for (p, is_truth) in marks {
        let (u, v, _) = view.project(p);
        let (x, y) = to_px(u, v);
        if *is_truth {
            for t in -7..=7 {
                for w in -1..=1 {
                    put(x + t, y + w, [0, 0, 0]);
                    put(x + w, y + t, [0, 0, 0]);
                }
            }
        } else {
            for step in 0..72 {
                let a = step as f64 * std::f64::consts::TAU / 72.0;
                for (r, c) in [(9.0, [0, 0, 0]), (8.0, [255, 255, 255]), (7.0, [255, 255, 255])] {
                    put(x + (r * a.cos()).round() as i64, y + (r * a.sin()).round() as i64, c);
                }
            }
        }
    }
    img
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
