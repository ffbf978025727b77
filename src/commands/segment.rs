//! `dsr segment`: run the segmentation network (or the oracle) over a frame directory, write label PNGs and
//! colour overlays, and print per-class IoU where the directory holds ground truth.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use perception::segmentation::iou::Confusion;
use perception::segmentation::postprocess::{overlay, Upsampling};
use perception::segmentation::refine::Refinement;
use perception::segmentation::{CnnSegmenter, OracleSegmenter, Segmenter, EXPECTED_CLASSES};
use robots::sensor::FrameDirReader;
use serde::Serialize;

/// The shipped model, relative to the repository root.
pub const DEFAULT_MODEL: &str = "models/segnet.onnx";

/// Arguments of `dsr segment`.
#[derive(Debug, Args)]
pub struct SegmentArgs {
    /// Frame directory (`dsr render`, or `heldout_frames/` of `dsr dataset`).
    #[arg(long)]
    pub frames: PathBuf,
    /// ONNX model file [default: models/segnet.onnx, the better of the two shipped variants].
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Output directory [default: FRAMES/segmentation].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Use the simulator's true labels instead of the network (oracle experiments; marked as such).
    #[arg(long)]
    pub oracle: bool,
    /// Network-to-frame upsampling of the labels: `bilinear` (logits interpolated, then argmax; the default
    /// everywhere) or `nearest` (blocks of the network-size argmax).
    #[arg(long, default_value = "bilinear")]
    pub upsample: Upsampling,
    /// Refinement of the network's output before the argmax: `guided` (the guided filter on the class
    /// probabilities with the shipped parameters; the default everywhere), `guided:RADIUS:EPS`, or `none`.
    #[arg(long, default_value = "guided")]
    pub refine: Refinement,
    /// Flip averaging: also segment each frame mirrored left to right and average the two class-probability
    /// maps before the refinement (held-out mean IoU 0.950 -> 0.954; twice the inference time).
    #[arg(long)]
    pub flip_average: bool,
    /// Segment at most this many frames.
    #[arg(long)]
    pub limit: Option<usize>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// What `dsr segment` reports.
#[derive(Debug, Serialize)]
pub struct SegmentSummary {
    /// The segmenter (engine and model, or oracle).
    pub segmenter: String,
    /// True for the oracle.
    pub oracle: bool,
    /// Frames segmented.
    pub frames: usize,
    /// Frames that had ground truth.
    pub frames_with_truth: usize,
    /// Mean wall time of one `segment` call (pre-processing, inference, argmax, upsampling), ms.
    pub ms_per_frame: f64,
    /// Per-class IoU over all frames with truth (class name, IoU or null when absent).
    pub iou: Vec<(String, Option<f64>)>,
    /// Mean IoU over engine, funnel and oil bottle.
    pub mean_iou_engine_funnel_bottle: Option<f64>,
    /// Where the images went.
    pub out: PathBuf,
}

/// The model path: as given, else the default relative to the working directory, else relative to this
/// source tree.
pub fn resolve_model(model: Option<&Path>) -> PathBuf {
    if let Some(m) = model {
        return m.to_path_buf();
    }
    let local = PathBuf::from(DEFAULT_MODEL);
    if local.exists() {
        return local;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join(DEFAULT_MODEL)
}

/// Runs `dsr segment`.
pub fn run(args: &SegmentArgs) -> anyhow::Result<()> {
    let reader = FrameDirReader::open(&args.frames)
        .with_context(|| format!("opening the frame directory {}", args.frames.display()))?;
    let mut seg: Box<dyn Segmenter> = if args.oracle {
        Box::new(OracleSegmenter)
    } else {
        Box::new(
            CnnSegmenter::load(resolve_model(args.model.as_deref()))?
                .with_upsampling(args.upsample)
                .with_refinement(args.refine)
                .with_flip_average(args.flip_average),
        )
    };
    let out = args.out.clone().unwrap_or_else(|| args.frames.join("segmentation"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let n = args.limit.map_or(reader.len(), |l| l.min(reader.len()));
    let mut confusion = Confusion::new(EXPECTED_CLASSES.len());
    let mut with_truth = 0;
    let mut seconds = 0.0;
    for i in 0..n {
        // Frames from real sensors have no truth: segment them all the same.
        let (frame, truth) = match reader.read(i) {
            Ok((f, t)) => (f, Some(t)),
            Err(_) => (reader.read_frame(i)?, None),
        };
        let t0 = Instant::now();
        let labels = seg.segment(&frame, truth.as_ref()).with_context(|| format!("frame {i}"))?;
        seconds += t0.elapsed().as_secs_f64();
        let stem = format!("frame_{:06}", frame.index);
        let p = out.join(format!("{stem}_seg.png"));
        labels.save(&p).with_context(|| format!("writing {}", p.display()))?;
        let p = out.join(format!("{stem}_overlay.png"));
        overlay(&frame.rgb, &labels, 0.5).save(&p).with_context(|| format!("writing {}", p.display()))?;
        if let Some(t) = &truth {
            confusion
                .add(&labels, &t.labels_rgb)
                .map_err(anyhow::Error::msg)
                .with_context(|| format!("frame {i}"))?;
            with_truth += 1;
        }
    }
    let iou = confusion.iou();
    let summary = SegmentSummary {
        segmenter: seg.name(),
        oracle: seg.is_oracle(),
        frames: n,
        frames_with_truth: with_truth,
        ms_per_frame: seconds * 1e3 / n.max(1) as f64,
        iou: EXPECTED_CLASSES.iter().map(|c| c.to_string()).zip(iou.iter().copied()).collect(),
        mean_iou_engine_funnel_bottle: if with_truth > 0 { confusion.mean_iou(&[1, 2, 3]) } else { None },
        out,
    };
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
        return Ok(());
    }
    println!(
        "segmenter    {}{}",
        summary.segmenter,
        if summary.oracle { "  [ORACLE: not a perception result]" } else { "" }
    );
    println!("frames       {} ({} with truth)", summary.frames, summary.frames_with_truth);
    println!("time         {:.1} ms/frame", summary.ms_per_frame);
    println!("out          {}", summary.out.display());
    if with_truth > 0 {
        println!("IoU per class:");
        for (name, v) in &summary.iou {
            match v {
                Some(v) => println!("  {name:<12} {v:.4}"),
                None => println!("  {name:<12} -"),
            }
        }
        if let Some(m) = summary.mean_iou_engine_funnel_bottle {
            println!("mean IoU (engine, funnel, oil bottle) {m:.4}");
        }
    }
    Ok(())
}
