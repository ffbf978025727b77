//! `dsr fuse`: dense semantic fusion of a frame sequence (simulator frame directory, TUM RGB-D or 7-Scenes)
//! into a labelled surfel cloud, with per-frame time, the trajectory in TUM format written every frame and,
//! when the sequence has reference poses, the ATE.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use perception::fusion::eval::ate;
use perception::fusion::io::{
    open_sequence, write_crops, write_surfels_ply_file, RigChoice, TrajectoryWriter,
};
use perception::fusion::{Fusion, FusionParams, InitMode, TrackingMode};
use serde::Serialize;

/// Where the per-frame label images come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LabelSource {
    /// The frames' true label images (an oracle standing in for the segmenter; reported as such).
    Truth,
    /// No labels (the cloud is unlabelled; the label term is off).
    None,
}

/// Tracking terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    /// Point-to-plane ICP only.
    Icp,
    /// ICP + photometric (grey) term.
    Rgb,
    /// ICP + label term (SegICP-DSR).
    Label,
    /// No tracking: poses from the prior (kinematics) only.
    None,
}

/// Initial guess per frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum InitArg {
    /// The previous pose.
    Previous,
    /// The previous pose moved by the head kinematics' motion.
    Kinematics,
    /// The head kinematics' pose itself.
    KinematicsAbsolute,
}

/// Arguments of `dsr fuse`.
#[derive(Debug, Args)]
pub struct FuseArgs {
    /// Sequence directory: a `dsr render` frame directory, a TUM RGB-D sequence or a 7-Scenes folder.
    #[arg(long)]
    pub frames: PathBuf,
    /// Output PLY of the fused cloud (x y z nx ny nz red green blue label confidence).
    #[arg(long)]
    pub out: PathBuf,
    /// Label source (simulator frames only; other formats have no labels).
    #[arg(long, value_enum, default_value = "truth")]
    pub labels: LabelSource,
    /// Tracking terms (`label` falls back to ICP when there are no labels).
    #[arg(long, value_enum, default_value = "label")]
    pub mode: ModeArg,
    /// Initial guess of each frame's pose.
    #[arg(long, value_enum, default_value = "previous")]
    pub init: InitArg,
    /// Register labels and colour with the frames' true rig (an oracle calibration) instead of the nominal
    /// Kinect1.
    #[arg(long)]
    pub oracle_calibration: bool,
    /// TUM trajectory file, written every frame (default: the output path with `.tum.txt`).
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Also write one PLY per label beside the output (`<stem>_<class>.ply`).
    #[arg(long)]
    pub crops: bool,
    /// Lowest surfel confidence written (default: the stability threshold, 10).
    #[arg(long)]
    pub min_confidence: Option<f32>,
    /// At most this many frames.
    #[arg(long)]
    pub limit: Option<usize>,
    /// TOML file of fusion parameter overrides (any `perception::fusion::FusionParams` fields by name;
    /// `--mode` and `--init` still apply).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// One JSON object per frame, then a summary object, instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Serialize)]
struct FrameLine {
    index: u64,
    ms: f64,
    surfels: usize,
    /// Position error of this frame against the reference, metres.
    position_error_m: Option<f64>,
    icp_correspondences: Option<usize>,
}

#[derive(Debug, Serialize)]
struct Summary {
    sequence: String,
    frames: usize,
    mode: &'static str,
    labels: &'static str,
    calibration: &'static str,
    mean_ms: f64,
    median_ms: f64,
    fps: f64,
    surfels: usize,
    points_written: usize,
    ate_rmse_m: Option<f64>,
    ate_rmse_aligned_m: Option<f64>,
    rot_rmse_deg: Option<f64>,
    ply: PathBuf,
    trajectory: PathBuf,
}

/// Runs `dsr fuse`.
pub fn run(args: &FuseArgs) -> anyhow::Result<()> {
    let rig = if args.oracle_calibration { RigChoice::Truth } else { RigChoice::Nominal };
    let seq = open_sequence(&args.frames, args.labels == LabelSource::Truth, rig)?;
    let mode = match args.mode {
        ModeArg::Icp => TrackingMode::Icp,
        ModeArg::Rgb => TrackingMode::IcpRgb,
        ModeArg::Label => TrackingMode::IcpLabel,
        ModeArg::None => TrackingMode::None,
    };
    let init = match args.init {
        InitArg::Previous => InitMode::Previous,
        InitArg::Kinematics => InitMode::PriorMotion,
        InitArg::KinematicsAbsolute => InitMode::PriorAbsolute,
    };
    let base = FusionParams::default().with_overrides(args.params.as_deref())?;
    let params = FusionParams { mode, init, ..base };
    let min_conf = args.min_confidence.unwrap_or(params.confidence_threshold);
    let mut fusion = Fusion::new(&seq.setup(), params)?;
    let traj_path = args.trajectory.clone().unwrap_or_else(|| args.out.with_extension("tum.txt"));
    let mut traj = TrajectoryWriter::create(&traj_path)?;
    let n = args.limit.map_or(seq.len(), |l| l.min(seq.len()));
    anyhow::ensure!(n > 0, "{}: no frames", seq.describe());
    let (mut est, mut truth, mut times) = (Vec::new(), Vec::new(), Vec::new());
    let mut any_labels = false;
    if !args.json {
        println!("{} — {} frames, mode {}", seq.describe(), n, mode.name());
        println!("{:>7} {:>9} {:>9} {:>11} {:>8}", "frame", "ms", "surfels", "pos err mm", "icp n");
    }
    for i in 0..n {
        let frame = seq.read(i).with_context(|| format!("reading frame {i}"))?;
        any_labels |= frame.labels.is_some();
        if i == 0 {
            // Anchor the map in the reference frame when there is one (the robot knows its first head pose).
            if let Some(t) = frame.t_world_camera_truth.or(frame.t_world_prior) {
                fusion.set_initial_pose(t);
            }
        }
        let report =
            fusion.process(&frame.input()).with_context(|| format!("fusing frame {}", frame.index))?;
        traj.write(frame.time_s, &report.t_world_camera)?;
        times.push(report.times.total_ms);
        let err = frame
            .t_world_camera_truth
            .map(|t| (t.translation.vector - report.t_world_camera.translation.vector).norm());
        if let Some(t) = frame.t_world_camera_truth {
            est.push(report.t_world_camera);
            truth.push(t);
        }
        let line = FrameLine {
            index: frame.index,
            ms: report.times.total_ms,
            surfels: report.surfels,
            position_error_m: err,
            icp_correspondences: report.tracking.map(|t| t.icp_correspondences),
        };
        if args.json {
            println!("{}", serde_json::to_string(&line)?);
        } else {
            println!(
                "{:>7} {:>9.1} {:>9} {:>11} {:>8}",
                line.index,
                line.ms,
                line.surfels,
                err.map_or("-".into(), |e| format!("{:.2}", e * 1e3)),
                line.icp_correspondences.map_or("-".into(), |c| c.to_string())
            );
        }
    }
    let written = write_surfels_ply_file(fusion.map().surfels(), min_conf, &args.out)?;
    if args.crops {
        let dir = args.out.parent().map(|p| p.to_path_buf()).unwrap_or_default();
        let stem =
            args.out.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| "cloud".into());
        for (label, path, count) in write_crops(fusion.map(), min_conf, &dir, &stem)? {
            if !args.json {
                println!("crop label {label}: {count} points -> {}", path.display());
            }
        }
    }
    let raw = ate(&est, &truth, false);
    let aligned = ate(&est, &truth, true);
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    // The first frame only seeds the map; report steady-state times from the second frame on.
    let steady = if times.len() > 1 { &times[1..] } else { &times[..] };
    let mean = steady.iter().sum::<f64>() / steady.len() as f64;
    let summary = Summary {
        sequence: seq.describe(),
        frames: n,
        mode: mode.name(),
        labels: if any_labels { "truth (oracle)" } else { "none" },
        calibration: if args.oracle_calibration { "true rig (oracle)" } else { "nominal rig" },
        mean_ms: mean,
        median_ms: sorted[sorted.len() / 2],
        fps: 1e3 / mean,
        surfels: fusion.map().len(),
        points_written: written,
        ate_rmse_m: raw.map(|a| a.rmse_m),
        ate_rmse_aligned_m: aligned.map(|a| a.rmse_m),
        rot_rmse_deg: raw.map(|a| a.rot_rmse_deg),
        ply: args.out.clone(),
        trajectory: traj_path,
    };
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!(
            "{} frames, {:.1} ms/frame mean ({:.1} Hz), {} surfels, {} points (confidence >= {min_conf}) -> {}",
            n,
            mean,
            summary.fps,
            summary.surfels,
            written,
            args.out.display()
        );
        println!("labels: {}; calibration: {}", summary.labels, summary.calibration);
        match (raw, aligned) {
            (Some(r), Some(a)) => println!(
                "ATE RMSE {:.2} mm (anchored at the first reference pose), {:.2} mm aligned; rotation RMSE {:.3} deg",
                r.rmse_m * 1e3,
                a.rmse_m * 1e3,
                r.rot_rmse_deg
            ),
            _ => println!("no reference poses: no ATE"),
        }
        println!("trajectory (TUM, written every frame): {}", summary.trajectory.display());
    }
    Ok(())
}
