//! `dsr estimate`: SegICP single-frame pose estimation over a frame directory: per-frame pose, error against
//! the truth when the frames carry it, and time.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use image::GrayImage;
use nalgebra::Isometry3;
use perception::candidates::CandidateParams;
use perception::cloud::{DepthParams, DepthProjector};
use perception::registration::{pose_error, ObjectModel, PoseError, PoseEstimate, SegIcp, SegIcpParams};
use robots::sensor::FrameDirReader;
use robots::Kinect1Rig;
use scenes::ObjectKind;
use serde::Serialize;

/// Arguments of `dsr estimate`.
#[derive(Debug, Args)]
pub struct EstimateArgs {
    /// Frame directory (`dsr render`).
    #[arg(long)]
    pub frames: PathBuf,
    /// Object to estimate: engine, funnel, oil_bottle or cap.
    #[arg(long, default_value = "engine")]
    pub object: String,
    /// Label images from `dsr segment` (`frame_NNNNNN_seg.png` in this directory); without it the frames' true
    /// label images are used (an oracle segmentation, reported as such).
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Register depth into the RGB camera with the frames' true rig (an oracle calibration) instead of the
    /// nominal Kinect1 rig.
    #[arg(long)]
    pub oracle_calibration: bool,
    /// Estimate every frame from scratch (no pruning around the previous frame's estimate).
    #[arg(long)]
    pub no_prune: bool,
    /// At most this many frames.
    #[arg(long)]
    pub limit: Option<usize>,
    /// One JSON object per frame, then a summary object, instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// One frame's result.
#[derive(Debug, Serialize)]
struct FrameLine {
    index: u64,
    crop_points: usize,
    /// `T_rgb_object`: the pose in the RGB camera frame.
    t_rgb_object: Option<Isometry3<f64>>,
    /// Error against the truth (symmetry-aware for the funnel, cap and bottle).
    error: Option<PoseError>,
    ms: f64,
    candidates_tried: usize,
    score: f64,
    failure: Option<String>,
}

/// The run's summary.
#[derive(Debug, Serialize)]
struct Summary {
    object: String,
    labels: String,
    calibration: String,
    frames: usize,
    estimated: usize,
    with_truth: usize,
    success_rate: Option<f64>,
    median_translation_mm: Option<f64>,
    median_rotation_deg: Option<f64>,
    median_ms: f64,
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(v[v.len() / 2])
}

/// Runs `dsr estimate`.
pub fn run(args: &EstimateArgs) -> anyhow::Result<()> {
    let kind = ObjectKind::with_defaults(&args.object)
        .filter(|k| k.class() != scenes::ObjectClass::Background)
        .with_context(|| {
            format!("unknown object {:?}: expected engine, funnel, oil_bottle or cap", args.object)
        })?;
    let reader = FrameDirReader::open(&args.frames)
        .with_context(|| format!("opening the frame directory {}", args.frames.display()))?;
    let model = ObjectModel::for_kind(&kind, &CandidateParams::default())?;
    let est = SegIcp::new(SegIcpParams::default());
    let n = args.limit.map_or(reader.len(), |l| l.min(reader.len()));
    let nominal = DepthProjector::from_rig(&Kinect1Rig::nominal());
    let labels_name = match &args.labels {
        Some(d) => format!("segmentation {}", d.display()),
        None => "ORACLE (true label images)".to_string(),
    };
    let calibration = if args.oracle_calibration { "ORACLE (true rig)" } else { "nominal Kinect1 rig" };
    if !args.json {
        println!("object       {}", kind.name());
        println!("labels       {labels_name}");
        println!("calibration  {calibration}");
        println!("frame  points   x_rgb     y_rgb     z_rgb   err_mm  err_deg    ms  tried  score");
    }
    let mut previous: Option<PoseEstimate> = None;
    let mut oracle: Option<(Kinect1Rig, DepthProjector)> = None;
    let (mut terr, mut rerr, mut times) = (vec![], vec![], vec![]);
    let (mut estimated, mut with_truth, mut successes) = (0, 0, 0);
    for i in 0..n {
        let (frame, truth) = match reader.read(i) {
            Ok((f, t)) => (f, Some(t)),
            Err(_) => (reader.read_frame(i).with_context(|| format!("reading frame {i}"))?, None),
        };
        let labels: GrayImage = match (&args.labels, &truth) {
            (Some(dir), _) => {
                let p = dir.join(format!("frame_{:06}_seg.png", frame.index));
                image::open(&p).with_context(|| format!("reading {}", p.display()))?.into_luma8()
            }
            (None, Some(t)) => t.labels_rgb.clone(),
            (None, None) => {
                anyhow::bail!("frame {i} has no true labels; pass --labels DIR from `dsr segment`")
            }
        };
        // The projector caches undistorted rays per IR pixel: rebuild it only when the frame's rig changes.
        if let (Some(t), true) = (&truth, args.oracle_calibration) {
            if oracle.as_ref().is_none_or(|(rig, _)| *rig != t.rig) {
                oracle = Some((t.rig, DepthProjector::from_rig(&t.rig)));
            }
        }
        let projector = match (&oracle, args.oracle_calibration && truth.is_some()) {
            (Some((_, p)), true) => p,
            _ => &nominal,
        };
        let t0 = std::time::Instant::now();
        let crop = projector
            .crop_from_depth_mm(&frame.depth_mm, &labels, kind.class().id(), &DepthParams::default())
            .with_context(|| format!("frame {i}: depth to points"))?;
        let result = est.estimate(&crop, &model, if args.no_prune { None } else { previous.as_ref() });
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        times.push(ms);
        let true_pose = truth.as_ref().and_then(|t| {
            let o = t.objects.iter().find(|o| o.class_id == kind.class().id())?;
            Some(t.t_world_rgb.inverse() * o.t_world_object)
        });
        let line = match result {
            Ok(e) => {
                estimated += 1;
                let error = true_pose.map(|tp| pose_error(&e.t_cloud_object, &tp, &model.symmetry));
                if let Some(err) = error {
                    with_truth += 1;
                    successes += err.success() as usize;
                    terr.push(err.translation_mm);
                    rerr.push(err.rotation_deg);
                }
                let l = FrameLine {
                    index: frame.index,
                    crop_points: crop.len(),
                    t_rgb_object: Some(e.t_cloud_object),
                    error,
                    ms,
                    candidates_tried: e.diagnostics.candidates_tried,
                    score: e.metric.score,
                    failure: None,
                };
                previous = Some(e);
                l
            }
            Err(err) => {
                if true_pose.is_some() {
                    with_truth += 1;
                }
                previous = None;
                FrameLine {
                    index: frame.index,
                    crop_points: crop.len(),
                    t_rgb_object: None,
                    error: None,
                    ms,
                    candidates_tried: 0,
                    score: 0.0,
                    failure: Some(err.to_string()),
                }
            }
        };
        if args.json {
            println!("{}", serde_json::to_string(&line)?);
        } else {
            match (&line.t_rgb_object, &line.failure) {
                (Some(t), _) => {
                    let p = t.translation.vector;
                    let (em, ed) = line.error.map_or(("-".into(), "-".into()), |e| {
                        (format!("{:.2}", e.translation_mm), format!("{:.2}", e.rotation_deg))
                    });
                    println!(
                        "{:5} {:7} {:9.4} {:9.4} {:9.4} {:>8} {:>8} {:5.1} {:6} {:6.3}",
                        line.index,
                        line.crop_points,
                        p.x,
                        p.y,
                        p.z,
                        em,
                        ed,
                        line.ms,
                        line.candidates_tried,
                        line.score
                    );
                }
                (None, Some(f)) => println!("{:5} {:7}  failed: {f}", line.index, line.crop_points),
                (None, None) => {}
            }
        }
    }
    let summary = Summary {
        object: kind.name().to_string(),
        labels: labels_name,
        calibration: calibration.to_string(),
        frames: n,
        estimated,
        with_truth,
        success_rate: (with_truth > 0).then(|| successes as f64 / with_truth as f64),
        median_translation_mm: median(terr),
        median_rotation_deg: median(rerr),
        median_ms: median(times).unwrap_or(0.0),
    };
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!(
            "estimated {}/{} frames; median {:.1} ms/frame (depth to points + crop + SegICP)",
            summary.estimated, summary.frames, summary.median_ms
        );
        if let (Some(s), Some(t), Some(r)) =
            (summary.success_rate, summary.median_translation_mm, summary.median_rotation_deg)
        {
            println!(
                "vs truth: success (< 50 mm, < 15 deg) {:.1} %, median error {t:.2} mm {r:.2} deg{}",
                100.0 * s,
                if model.symmetry != perception::registration::Symmetry::None {
                    " (symmetry-aware)"
                } else {
                    ""
                }
            );
        }
    }
    Ok(())
}
