//! Experiment 1, the LabelFusion benchmark analog: seeded cluttered scenes, each a head sweep of Kinect1
//! frames; per frame the SegICP pose from that frame alone and the SegICP-DSR pose from the map fused up to
//! that frame, for the engine, the funnel and the oil bottle, scored against the simulator's truth (success:
//! < 50 mm and < 15°; symmetry-aware for the funnel and the bottle). An oracle-pose row (the truth, scored by
//! the same code) is the ceiling.
//!
//! A trial is one scene sweep (fusion is sequential in the frames), so `--shard I/N` splits by scene. A frame
//! counts for an object (`scored`) when at least `min_visible_px` of the object's pixels are visible in the
//! frame's true label image: the benchmark scores objects in view, as LabelFusion's annotations do.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use image::GrayImage;
use indicatif::{ProgressBar, ProgressStyle};
use perception::registration::{pose_error, PoseError, SelectionMetric};
use robots::sensor::PoseRecord;
use scenes::{CameraTrajectory, Scene};
use serde::{Deserialize, Serialize};

use crate::pipeline::calibration::CalibrationUsed;
use crate::pipeline::capture::SimSession;
use crate::pipeline::estimate::{CalibrationSource, LabelSource, ObjectEstimate, Perceiver};
use crate::pipeline::records::mean_std;
use crate::pipeline::sweep::{FrameRequest, Schedule, StageTimes, Sweep};
use crate::report::charts::{histogram_svg, lines_svg, scatter_svg};
use crate::report::HtmlReport;

use super::manifest::{write_output, Manifest};
use super::paper;
use super::setup::{PerceptionConfig, PerceptionOptions};
use super::shard::Shard;

/// The experiment's name in manifests.
pub const EXPERIMENT: &str = "exp1";

/// Method keys in the records, in report order.
pub const METHODS: [&str; 3] = ["segicp", "segicp-dsr", "oracle-pose"];

/// Scene seeds tried per trial when a seed's clutter cannot be placed (the first that instantiates is used).
const PLACEMENT_ATTEMPTS: u64 = 16;

/// Display name of a method key.
pub fn method_name(key: &str) -> &str {
    match key {
        "segicp" => "SegICP",
        "segicp-dsr" => "SegICP-DSR",
        "oracle-pose" => "oracle pose (ceiling)",
        other => other,
    }
}

/// What must match across shards (the manifest's `config`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Exp1Config {
    /// Run seed: trial `k` uses scene seed `seed * 10000 + k * 16 + attempt`.
    pub seed: u64,
    /// Scene sweeps (trials).
    pub scenes: usize,
    /// Frames per sweep.
    pub frames: usize,
    /// Builtin scene names or scene files, cycled over the trials.
    pub scene_set: Vec<String>,
    /// Visible pixels (true label image) for an object to count in a frame.
    pub min_visible_px: usize,
    /// Labels, calibration, device.
    pub perception: PerceptionConfig,
}

/// One trial: a scene and its base seed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TrialSpec {
    /// Trial index.
    pub index: usize,
    /// Scene name or path.
    pub scene: String,
    /// First scene seed tried.
    pub base_seed: u64,
}

impl TrialSpec {
    /// Readable key, e.g. `cluttered_2@10016`.
    pub fn key(&self) -> String {
        format!("{}@{}", self.scene, self.base_seed)
    }
}

/// Every trial of a configuration, in trial order.
pub fn trials(cfg: &Exp1Config) -> Vec<TrialSpec> {
    (0..cfg.scenes)
        .map(|k| TrialSpec {
            index: k,
            scene: cfg.scene_set[k % cfg.scene_set.len()].clone(),
            base_seed: cfg.seed * 10_000 + k as u64 * PLACEMENT_ATTEMPTS,
        })
        .collect()
}

/// One line of `results.jsonl`: one object in one frame from one method.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Exp1Record {
    /// Always `exp1`.
    pub experiment: String,
    /// Trial index (the scene sweep).
    pub trial: usize,
    /// Scene name.
    pub scene: String,
    /// Scene seed actually used (placement, sensor noise).
    pub scene_seed: u64,
    /// Run seed.
    pub seed: u64,
    /// Frame index within the sweep.
    pub frame: u64,
    /// Object name.
    pub object: String,
    /// `segicp`, `segicp-dsr` or `oracle-pose`.
    pub method: String,
    /// Label source (oracle = the simulator's label images).
    pub labels: LabelSource,
    /// Calibration source (oracle = the simulator's true device).
    pub calibration: CalibrationSource,
    /// The robot's Kinect (device seed).
    pub device_seed: u64,
    /// The object's visible pixels in the frame's true label image.
    pub visible_px: usize,
    /// Whether the frame counts for this object (`visible_px >= min_visible_px`).
    pub scored: bool,
    /// IoU of the CNN's pixels of this object's class with the true ones (CNN labels only).
    pub label_iou: Option<f64>,
    /// Estimated `T_world_object`.
    pub estimate: Option<PoseRecord>,
    /// Why there is no estimate.
    pub failure: Option<String>,
    /// Error vs truth.
    pub error: Option<PoseError>,
    /// < 50 mm and < 15°.
    pub success: bool,
    /// The estimator's model-to-scene agreement at its pose.
    pub metric: Option<SelectionMetric>,
    /// Points in the object's crop.
    pub crop_points: usize,
    /// Crop + registration wall time for this object, ms.
    pub register_ms: f64,
    /// The frame's stage timings (shared by its records), ms.
    pub times: StageTimes,
    /// Surfels in the map after the frame.
    pub surfels: usize,
    /// Package version.
    pub version: String,
}

/// The robot's perception for a run: camera belief, CNN, all three object models.
pub struct Exp1Perception {
    /// SegICP / SegICP-DSR for the engine, funnel and oil bottle.
    pub perceiver: Perceiver,
    /// The CNN for CNN labels.
    pub cnn: Option<perception::segmentation::CnnSegmenter<perception::segmentation::PureRustBackend>>,
    /// Where the camera parameters came from.
    pub calibration_used: CalibrationUsed,
    /// Fusion parameters of the sweeps' maps.
    pub fusion: perception::fusion::FusionParams,
    /// How the sweeps' frames are scheduled.
    pub schedule: Schedule,
}

impl Exp1Perception {
    /// Loads the CNN, gets the camera parameters (calibrating and caching if asked and missing), builds the
    /// models. The robot's base pose is read from each scene at run time. The sweeps fuse with `fusion` (the
    /// run's recorded configuration).
    pub fn new(opts: &PerceptionOptions, fusion: perception::fusion::FusionParams) -> anyhow::Result<Self> {
        let (camera, calibration_used, cnn) = opts.camera_and_cnn()?;
        let mut perceiver =
            Perceiver::with_camera(&camera, opts.label_source(), nalgebra::Isometry3::identity())?;
        perceiver.upright = opts.upright;
        let schedule = Schedule::from_sequential_flag(opts.sequential);
        Ok(Self { perceiver, cnn, calibration_used, fusion, schedule })
    }
}

/// The scene's head trajectory resampled to `frames` poses (a sweep keeps its range and passes, so more
/// frames mean smaller steps between frames).
pub fn resampled_trajectory(t: &CameraTrajectory, frames: usize) -> CameraTrajectory {
    match t {
        CameraTrajectory::HeadSweep { pan, tilt, passes, .. } => {
            CameraTrajectory::HeadSweep { pan: *pan, tilt: *tilt, frames, passes: *passes }
        }
        CameraTrajectory::Keyframes { keyframes, .. } => {
            CameraTrajectory::Keyframes { keyframes: keyframes.clone(), frames: Some(frames) }
        }
    }
}

/// Pixels of `class` in `truth`, and the IoU of `cnn`'s pixels of that class with them.
fn visibility(truth: &GrayImage, cnn: Option<&GrayImage>, class: u8) -> (usize, Option<f64>) {
    let visible = truth.pixels().filter(|p| p[0] == class).count();
    let iou = cnn.map(|c| {
        let (mut inter, mut union) = (0usize, 0usize);
        for (a, b) in c.pixels().zip(truth.pixels()) {
            let (x, y) = (a[0] == class, b[0] == class);
            inter += (x && y) as usize;
            union += (x || y) as usize;
        }
        if union == 0 {
            1.0
        } else {
            inter as f64 / union as f64
        }
    });
    (visible, iou)
}

/// What running (a shard of) the experiment produced.
pub struct Exp1Run {
    /// The manifest written.
    pub manifest: Manifest,
    /// The records written.
    pub records: Vec<Exp1Record>,
    /// Where the camera parameters came from.
    pub calibration_used: CalibrationUsed,
    /// Wall time, s.
    pub wall_s: f64,
}

/// Instantiates trial `t`'s scene on the first seed (of [`PLACEMENT_ATTEMPTS`]) whose clutter can be placed.
fn trial_session(t: &TrialSpec, scene: &Scene, device_seed: u64) -> anyhow::Result<SimSession> {
    let mut last = None;
    for attempt in 0..PLACEMENT_ATTEMPTS {
        match SimSession::with_device(scene, t.base_seed + attempt, device_seed, true) {
            Ok(s) => return Ok(s),
            Err(e) => last = Some(e),
        }
    }
    Err(last.unwrap_or_else(|| anyhow::anyhow!("no placement attempt")))
        .with_context(|| format!("trial {}: no seed of {} placed the scene", t.index, t.key()))
}

/// Runs the trials of `shard` and writes `results.jsonl`, `manifest.json` and the report to `out`.
pub fn run(
    cfg: &Exp1Config,
    opts: &PerceptionOptions,
    shard: Shard,
    out: &Path,
    show_progress: bool,
) -> anyhow::Result<Exp1Run> {
    let t_start = Instant::now();
    anyhow::ensure!(cfg.scenes > 0, "--scenes must be at least 1");
    anyhow::ensure!(cfg.frames > 0, "--frames must be at least 1");
    anyhow::ensure!(!cfg.scene_set.is_empty(), "--scene-set must name at least one scene");
    // Resolve every scene and check the output directory before the long work: bad input fails at once.
    let scenes: BTreeMap<String, Scene> = cfg
        .scene_set
        .iter()
        .map(|name| {
            Ok((name.clone(), Scene::resolve(name).with_context(|| format!("unknown scene `{name}`"))?))
        })
        .collect::<anyhow::Result<_>>()?;
    super::manifest::ensure_output_dir(out)?;
    let all = trials(cfg);
    let keys: Vec<String> = all.iter().map(TrialSpec::key).collect();
    let mut manifest = Manifest::new(EXPERIMENT, cfg, shard, &keys)?;
    let mine: Vec<&TrialSpec> = all.iter().filter(|t| shard.selects(t.index)).collect();

    let mut p = Exp1Perception::new(opts, cfg.perception.fusion.clone())?;
    let bar = if show_progress {
        ProgressBar::new((mine.len() * cfg.frames) as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames {elapsed} eta {eta} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut records = Vec::new();
    for t in mine {
        let t_trial = Instant::now();
        bar.set_message(t.key());
        let mut session = trial_session(t, &scenes[&t.scene], opts.device_seed)?;
        session.inst.camera_trajectory = resampled_trajectory(&session.inst.camera_trajectory, cfg.frames);
        p.perceiver.t_world_base = session.inst.robot.t_world_base;
        let n_before = records.len();
        run_sweep(cfg, t, &mut session, &mut p, &mut records, &bar)?;
        let ok =
            records[n_before..].iter().filter(|r| r.scored && r.success && r.method == "segicp-dsr").count();
        let scored = records[n_before..].iter().filter(|r| r.scored && r.method == "segicp-dsr").count();
        tracing::info!(
            trial = t.index,
            scene = %t.scene,
            scene_seed = session.inst.seed,
            seconds = t_trial.elapsed().as_secs_f64(),
            "SegICP-DSR successes {ok}/{scored}"
        );
    }
    bar.finish_and_clear();
    write_output(out, &mut manifest, &records)?;
    Ok(Exp1Run {
        manifest,
        records,
        calibration_used: p.calibration_used,
        wall_s: t_start.elapsed().as_secs_f64(),
    })
}

/// One scene sweep: every frame, both methods, every object, plus the oracle-pose ceiling.
fn run_sweep(
    cfg: &Exp1Config,
    t: &TrialSpec,
    session: &mut SimSession,
    p: &mut Exp1Perception,
    records: &mut Vec<Exp1Record>,
    bar: &ProgressBar,
) -> anyhow::Result<()> {
    let head = session.head_poses();
    let perceiver = &p.perceiver;
    let mut sweep = Sweep::new(perceiver, p.fusion.clone(), p.schedule)?;
    let plan = FrameRequest::plan(&head, 0, cfg.frames);
    for i in 0..cfg.frames {
        let f = sweep.step(session, perceiver, p.cnn.as_mut(), &plan, i)?;
        for (k, model) in perceiver.models.iter().enumerate() {
            let class = model.class.id();
            let (visible_px, label_iou) = visibility(&f.truth.labels_rgb, f.cnn_labels.as_ref(), class);
            let Some(truth) = f.truth.objects.iter().find(|o| o.class_id == class) else {
                continue; // the scene has no such object
            };
            let t_true = truth.t_world_object;
            let base = Exp1Record {
                experiment: EXPERIMENT.into(),
                trial: t.index,
                scene: t.scene.clone(),
                scene_seed: session.inst.seed,
                seed: cfg.seed,
                frame: i as u64,
                object: model.name.clone(),
                method: String::new(),
                labels: perceiver.labels,
                calibration: perceiver.calibration,
                device_seed: session.device_seed,
                visible_px,
                scored: visible_px >= cfg.min_visible_px,
                label_iou,
                estimate: None,
                failure: None,
                error: None,
                success: false,
                metric: None,
                crop_points: 0,
                register_ms: 0.0,
                times: f.times,
                surfels: f.surfels,
                version: env!("CARGO_PKG_VERSION").into(),
            };
            let score = |method: &str, est: &ObjectEstimate| {
                let error = est.t_world_object.as_ref().ok().map(|e| pose_error(e, &t_true, &model.symmetry));
                Exp1Record {
                    method: method.into(),
                    estimate: est.t_world_object.as_ref().ok().map(PoseRecord::from),
                    failure: est.t_world_object.as_ref().err().cloned(),
                    success: error.map(|e| e.success()).unwrap_or(false),
                    error,
                    metric: est.estimate.as_ref().map(|e| e.metric),
                    crop_points: est.crop_points,
                    register_ms: est.ms,
                    ..base.clone()
                }
            };
            records.push(score("segicp", &f.single[k]));
            records.push(score("segicp-dsr", &f.fused[k]));
            let oracle = pose_error(&t_true, &t_true, &model.symmetry);
            records.push(Exp1Record {
                method: "oracle-pose".into(),
                estimate: Some(PoseRecord::from(&t_true)),
                success: oracle.success(),
                error: Some(oracle),
                ..base
            });
        }
        bar.inc(1);
    }
    Ok(())
}

/// One row of the summary: a method on an object (or on all objects).
#[derive(Clone, Debug, Serialize)]
pub struct Exp1Row {
    /// Method display name.
    pub method: String,
    /// Object name, or `all`.
    pub object: String,
    /// Scored (object, frame) pairs.
    pub frames: usize,
    /// Of those, with an estimate.
    pub estimated: usize,
    /// Successes (< 50 mm and < 15°).
    pub successes: usize,
    /// Success rate, percent.
    pub success_percent: f64,
    /// Mean translation error over successes, mm.
    pub translation_mm_mean: f64,
    /// Its standard deviation, mm.
    pub translation_mm_std: f64,
    /// Mean rotation error over successes, degrees.
    pub rotation_deg_mean: f64,
    /// Its standard deviation, degrees.
    pub rotation_deg_std: f64,
    /// Median translation error over all scored estimates, mm.
    pub translation_mm_median_all: f64,
    /// Mean registration time per object, ms.
    pub register_ms_mean: f64,
    /// Mean IoU of the CNN's pixels of the object's class with the true ones (CNN labels only).
    pub label_iou_mean: Option<f64>,
    /// The paper's numbers for this method (overall rows only).
    pub paper: Option<PaperRow>,
}

/// The paper's row, serialisable.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PaperRow {
    /// Success rate, percent.
    pub success_percent: f64,
    /// Mean translation error, mm.
    pub translation_mm_mean: f64,
    /// Its σ, mm.
    pub translation_mm_std: f64,
    /// Mean rotation error, degrees.
    pub rotation_deg_mean: f64,
    /// Its σ, degrees.
    pub rotation_deg_std: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

fn row(method: &str, object: &str, rs: &[&Exp1Record]) -> Exp1Row {
    let ok: Vec<&PoseError> = rs.iter().filter(|r| r.success).filter_map(|r| r.error.as_ref()).collect();
    let (tm, ts) = mean_std(&ok.iter().map(|e| e.translation_mm).collect::<Vec<_>>());
    let (rm, rsd) = mean_std(&ok.iter().map(|e| e.rotation_deg).collect::<Vec<_>>());
    let (ms, _) = mean_std(&rs.iter().map(|r| r.register_ms).collect::<Vec<_>>());
    let paper = (object == "all").then(|| paper::exp1_row(method_name(method))).flatten().map(|p| PaperRow {
        success_percent: p.success_percent,
        translation_mm_mean: p.translation_mm_mean,
        translation_mm_std: p.translation_mm_std,
        rotation_deg_mean: p.rotation_deg_mean,
        rotation_deg_std: p.rotation_deg_std,
    });
    Exp1Row {
        method: method_name(method).into(),
        object: object.into(),
        frames: rs.len(),
        estimated: rs.iter().filter(|r| r.error.is_some()).count(),
        successes: ok.len(),
        success_percent: 100.0 * ok.len() as f64 / rs.len().max(1) as f64,
        translation_mm_mean: tm,
        translation_mm_std: ts,
        rotation_deg_mean: rm,
        rotation_deg_std: rsd,
        translation_mm_median_all: median(
            rs.iter().filter_map(|r| r.error.map(|e| e.translation_mm)).collect(),
        ),
        register_ms_mean: ms,
        label_iou_mean: {
            let ious: Vec<f64> = rs.iter().filter_map(|r| r.label_iou).collect();
            (!ious.is_empty()).then(|| mean_std(&ious).0)
        },
        paper,
    }
}

/// Summary rows over the scored records: per method, overall first, then per object.
pub fn summarize(records: &[Exp1Record]) -> Vec<Exp1Row> {
    let mut objects: Vec<&str> = records.iter().map(|r| r.object.as_str()).collect();
    objects.sort();
    objects.dedup();
    let mut rows = Vec::new();
    for m in METHODS {
        let of_m: Vec<&Exp1Record> = records.iter().filter(|r| r.method == m && r.scored).collect();
        if of_m.is_empty() {
            continue;
        }
        rows.push(row(m, "all", &of_m));
        for o in &objects {
            let of_o: Vec<&Exp1Record> = of_m.iter().copied().filter(|r| r.object == *o).collect();
            rows.push(row(m, o, &of_o));
        }
    }
    rows
}

fn f1(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.1}")
    } else {
        "–".into()
    }
}

fn f2(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.2}")
    } else {
        "–".into()
    }
}

/// The summary as a text table with the paper's column.
pub fn table_text(rows: &[Exp1Row]) -> String {
    let mut s = format!(
        "{:<22} {:<11} {:>7} {:>8} {:>18} {:>16} {:>8}   {:>26}\n",
        "method", "object", "frames", "success", "trans mm (σ)", "rot ° (σ)", "ms", "paper: success, mm, °"
    );
    for r in rows {
        let paper = r.paper.map_or(String::new(), |p| {
            format!(
                "{:.1}%, {:.1} ({:.1}), {:.2} ({:.2})",
                p.success_percent,
                p.translation_mm_mean,
                p.translation_mm_std,
                p.rotation_deg_mean,
                p.rotation_deg_std
            )
        });
        s += &format!(
            "{:<22} {:<11} {:>7} {:>7.1}% {:>9} ({:>6}) {:>7} ({:>5}) {:>8}   {:>26}\n",
            r.method,
            r.object,
            r.frames,
            r.success_percent,
            f2(r.translation_mm_mean),
            f2(r.translation_mm_std),
            f2(r.rotation_deg_mean),
            f2(r.rotation_deg_std),
            f1(r.register_ms_mean),
            paper
        );
    }
    s
}

/// Parses `results.jsonl` lines, naming the line that is malformed.
pub fn parse_lines(lines: &[String]) -> anyhow::Result<Vec<Exp1Record>> {
    lines
        .iter()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l)
                .with_context(|| format!("results.jsonl line {}: not an exp1 record", i + 1))
        })
        .collect()
}

/// Borrowed views of named series, as the chart functions take them.
fn as_refs<T>(s: &[(String, Vec<T>)]) -> Vec<(&str, &[T])> {
    s.iter().map(|(n, v)| (n.as_str(), v.as_slice())).collect()
}

/// At most `n` evenly spaced elements (deterministic thinning for plots).
fn thin<T: Copy>(v: &[T], n: usize) -> Vec<T> {
    if v.len() <= n {
        return v.to_vec();
    }
    (0..n).map(|i| v[i * v.len() / n]).collect()
}

/// Points per series in the scatter plots (thinned evenly beyond this, said in the caption).
const SCATTER_POINTS: usize = 2500;

/// The report builder `dsr merge` calls: `report.html` and `plots/*.svg` in `out` from the records; returns the
/// summary table.
pub fn build_report(out: &Path, manifest: &Manifest, lines: &[String]) -> anyhow::Result<String> {
    let records = parse_lines(lines)?;
    let rows = summarize(&records);
    let mut table = table_text(&rows);
    if let Some(note) = manifest.coverage_note() {
        table += &note;
        table += "\n";
    }
    let cfg: Option<Exp1Config> = serde_json::from_value(manifest.config.clone()).ok();
    let plots = out.join("plots");
    std::fs::create_dir_all(&plots).with_context(|| format!("creating {}", plots.display()))?;

    let mut report =
        HtmlReport::new("Experiment 1: SegICP vs SegICP-DSR on seeded cluttered scenes (LabelFusion analog)");
    let labels = records.first().map(|r| r.labels);
    let calibration = records.first().map(|r| r.calibration);
    let scored: usize = records.iter().filter(|r| r.scored && r.method == "segicp").count();
    let frames: std::collections::BTreeSet<(usize, u64)> =
        records.iter().map(|r| (r.trial, r.frame)).collect();
    report.paragraph(&format!(
        "{} of {} scene sweeps ({}), {} frames, {} scored object-frames (object visible with at least {} px). \
         Stages: rendering and noise simulated; labels {}; calibration {}; tracking, fusion and registration real. \
         Success: < 50 mm and < 15° (symmetry-aware for the funnel and the oil bottle). Errors over successes. \
         Version {}, config fingerprint {}.",
        manifest.trials.len(),
        manifest.trials_total,
        if manifest.shard.count > 1 {
            format!("shard {}", manifest.shard)
        } else if !manifest.missing_shards.is_empty() {
            "a PARTIAL merge".into()
        } else {
            "all shards".into()
        },
        frames.len(),
        scored,
        cfg.as_ref().map_or(0, |c| c.min_visible_px),
        labels.map_or("?", |l| match l {
            LabelSource::Cnn => "real (CNN)",
            LabelSource::Oracle => "ORACLE (true label images)",
        }),
        calibration.map_or("?", |c| match c {
            CalibrationSource::Calibrated => "real (fitted by dsr calibrate)",
            CalibrationSource::Nominal => "nominal (uncalibrated)",
            CalibrationSource::Oracle => "ORACLE (the true device)",
        }),
        manifest.version,
        manifest.fingerprint
    ));
    if let Some(note) = manifest.coverage_note() {
        report.paragraph(&note);
    }
    if let Some(c) = &cfg {
        report.paragraph(&format!(
            "Configuration: seed {}, {} scenes × {} frames, scene set {}, device seed {}.",
            c.seed,
            c.scenes,
            c.frames,
            c.scene_set.join(", "),
            c.perception.device_seed
        ));
        report.paragraph(super::lines::registration_text(c.perception.upright));
    }
    report.heading("Accuracy (ours beside the paper's LabelFusion numbers, 4493 frames)");
    let table_rows: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let p = r.paper;
            vec![
                r.method.clone(),
                r.object.clone(),
                r.frames.to_string(),
                format!("{:.1}", r.success_percent),
                p.map_or(String::new(), |p| format!("{:.1}", p.success_percent)),
                format!("{} ({})", f2(r.translation_mm_mean), f2(r.translation_mm_std)),
                p.map_or(String::new(), |p| {
                    format!("{:.1} ({:.1})", p.translation_mm_mean, p.translation_mm_std)
                }),
                format!("{} ({})", f2(r.rotation_deg_mean), f2(r.rotation_deg_std)),
                p.map_or(String::new(), |p| {
                    format!("{:.2} ({:.2})", p.rotation_deg_mean, p.rotation_deg_std)
                }),
                f2(r.translation_mm_median_all),
                f1(r.register_ms_mean),
                r.label_iou_mean.map_or("–".into(), |v| format!("{v:.3}")),
            ]
        })
        .collect();
    report.table(
        &[
            "method",
            "object",
            "scored frames",
            "success %",
            "paper success %",
            "trans mm mean (σ)",
            "paper mm (σ)",
            "rot ° mean (σ)",
            "paper ° (σ)",
            "median mm (all)",
            "register ms",
            "CNN IoU",
        ],
        &table_rows,
    );
    report.paragraph(
        "The oracle-pose row scores the simulator's true pose with the same code: the ceiling (100 %, 0 mm by \
         construction), which checks the scoring and the visibility filter.",
    );

    // Histograms of the errors over successes, per method.
    let real = ["segicp", "segicp-dsr"];
    let errs = |m: &str, f: fn(&PoseError) -> f64| -> Vec<f64> {
        records
            .iter()
            .filter(|r| r.method == m && r.scored && r.success)
            .filter_map(|r| r.error.as_ref().map(f))
            .collect()
    };
    let mut figures: Vec<(String, String, String)> = Vec::new();
    let t_series: Vec<(String, Vec<f64>)> =
        real.iter().map(|m| (method_name(m).to_string(), errs(m, |e| e.translation_mm))).collect();
    let r_series: Vec<(String, Vec<f64>)> =
        real.iter().map(|m| (method_name(m).to_string(), errs(m, |e| e.rotation_deg))).collect();
    figures.push((
        "hist_translation".into(),
        histogram_svg("Translation error over successes", "mm", &as_refs(&t_series), 40)?,
        "Translation error histogram (successes), per method".into(),
    ));
    figures.push((
        "hist_rotation".into(),
        histogram_svg("Rotation error over successes", "degrees", &as_refs(&r_series), 40)?,
        "Rotation error histogram (successes), per method".into(),
    ));
    // Per-frame scatter over the whole benchmark, like the paper's per-frame error plots.
    let mut order: BTreeMap<(usize, u64), usize> = BTreeMap::new();
    for r in &records {
        let n = order.len();
        order.entry((r.trial, r.frame)).or_insert(n);
    }
    let pts = |m: &str, f: fn(&PoseError) -> f64| -> Vec<(f64, f64)> {
        let v: Vec<(f64, f64)> = records
            .iter()
            .filter(|r| r.method == m && r.scored)
            .filter_map(|r| r.error.as_ref().map(|e| (order[&(r.trial, r.frame)] as f64, f(e))))
            .collect();
        thin(&v, SCATTER_POINTS)
    };
    for (name, f, unit, clip, caption) in [
        (
            "scatter_translation",
            (|e: &PoseError| e.translation_mm) as fn(&PoseError) -> f64,
            "translation error, mm",
            100.0,
            "Per-frame translation error over all scored object-frames (clipped at 100 mm)",
        ),
        (
            "scatter_rotation",
            |e: &PoseError| e.rotation_deg,
            "rotation error, °",
            30.0,
            "Per-frame rotation error (clipped at 30°)",
        ),
    ] {
        let s: Vec<(String, Vec<(f64, f64)>)> =
            real.iter().map(|m| (method_name(m).to_string(), pts(m, f))).collect();
        let refs: Vec<(&str, &[(f64, f64)])> = s.iter().map(|(n, v)| (n.as_str(), v.as_slice())).collect();
        figures.push((
            name.into(),
            scatter_svg(caption, "frame (all sweeps in order)", unit, &refs, Some(clip))?,
            format!("{caption}; at most {SCATTER_POINTS} points per method, evenly thinned"),
        ));
    }
    // Mean error against the frame number in the sweep: the map's effect as it grows.
    let by_frame = |m: &str| -> Vec<(f64, f64)> {
        let mut acc: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
        for r in records.iter().filter(|r| r.method == m && r.scored) {
            if let Some(e) = r.error {
                let a = acc.entry(r.frame).or_insert((0.0, 0));
                a.0 += e.translation_mm.min(100.0);
                a.1 += 1;
            }
        }
        acc.into_iter().map(|(f, (s, n))| (f as f64, s / n as f64)).collect()
    };
    let s: Vec<(String, Vec<(f64, f64)>)> =
        real.iter().map(|m| (method_name(m).to_string(), by_frame(m))).collect();
    let refs: Vec<(&str, &[(f64, f64)])> = s.iter().map(|(n, v)| (n.as_str(), v.as_slice())).collect();
    figures.push((
        "error_by_frame".into(),
        lines_svg(
            "Mean translation error by frame in the sweep",
            "frame in sweep",
            "mm (each clipped at 100)",
            &refs,
        )?,
        "Mean translation error against the frame number, over scenes and objects (errors clipped at 100 mm)"
            .into(),
    ));
    report.heading("Plots");
    report.begin_row();
    for (name, svg, caption) in &figures {
        let path = plots.join(format!("{name}.svg"));
        std::fs::write(&path, svg).with_context(|| format!("writing {}", path.display()))?;
        report.svg(svg, caption);
    }
    report.end_row();

    // Timings per stage, over frames.
    let mut seen = std::collections::BTreeSet::new();
    let frame_times: Vec<StageTimes> =
        records.iter().filter(|r| seen.insert((r.trial, r.frame))).map(|r| r.times).collect();
    let stat = |f: fn(&StageTimes) -> f64| f1(mean_std(&frame_times.iter().map(f).collect::<Vec<_>>()).0);
    report.heading("Mean stage times per frame (ms; the machine was shared)");
    report.table(
        &[
            "render",
            "segment",
            "SegICP (3 objects)",
            "fuse",
            "SegICP-DSR (3 objects)",
            "frame (sweep wall / frames)",
        ],
        &[vec![
            stat(|t| t.render_ms),
            stat(|t| t.segment_ms),
            stat(|t| t.single_ms),
            stat(|t| t.fuse_ms),
            stat(|t| t.fused_ms),
            stat(|t| t.frame_ms),
        ]],
    );
    report.paragraph(crate::pipeline::sweep::OVERLAP_NOTE);
    report.heading("Trials");
    let trial_rows: Vec<Vec<String>> = manifest
        .trials
        .iter()
        .map(|t| {
            let rs: Vec<&Exp1Record> = records.iter().filter(|r| r.trial == t.index && r.scored).collect();
            let rate = |m: &str| {
                let of: Vec<_> = rs.iter().filter(|r| r.method == m).collect();
                format!(
                    "{:.1}",
                    100.0 * of.iter().filter(|r| r.success).count() as f64 / of.len().max(1) as f64
                )
            };
            vec![
                t.index.to_string(),
                t.key.clone(),
                rs.first().map_or(String::new(), |r| r.scene_seed.to_string()),
                rs.iter().filter(|r| r.method == "segicp").count().to_string(),
                rate("segicp"),
                rate("segicp-dsr"),
            ]
        })
        .collect();
    report.table(&["trial", "key", "scene seed", "scored", "SegICP %", "SegICP-DSR %"], &trial_rows);
    report.paragraph(&format!("Paper: {}.", paper::CITATION));
    report.write(&out.join("report.html"))?;
    Ok(table)
}
