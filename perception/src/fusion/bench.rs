//! Timing of the whole pipeline, per stage, on a sequence held in memory: the synthetic 640x480 tabletop
//! sweep made here ([`BenchSequence::synthetic`]) or any rendered or recorded sequence the caller fills in
//! (`dsr bench fusion` renders the default scene with the simulator). The criterion bench
//! (`perception/benches/fusion.rs`) and the command both use this module.

use nalgebra::{Isometry3, Point3};
use serde::Serialize;

use super::camera::FusionCamera;
use super::error::FusionError;
use super::eval::{ate, score_surface, AteReport, SurfaceScore};
use super::params::{FusionParams, TrackingMode};
use super::pipeline::{FrameInput, Fusion, SensorSetup, StageTimes};
use super::surfel::Surfel;
use super::synthetic::{head_sweep, SyntheticScene};

/// One frame of a benchmark sequence.
#[derive(Clone, Debug)]
pub struct BenchFrame {
    /// Depth image (depth camera).
    pub depth: robots::sensor::DepthImage,
    /// Colour image (colour camera of the setup).
    pub rgb: Option<image::RgbImage>,
    /// Label image (colour camera of the setup).
    pub labels: Option<image::GrayImage>,
    /// True `T_world_camera` (depth camera), for ATE.
    pub truth: Option<Isometry3<f64>>,
    /// A prior `T_world_camera` (head kinematics), for the prior init modes.
    pub prior: Option<Isometry3<f64>>,
}

/// A sequence held in memory, with its cameras.
#[derive(Clone, Debug)]
pub struct BenchSequence {
    /// What it is, for tables.
    pub name: String,
    /// The cameras.
    pub setup: SensorSetup,
    /// Metres per depth unit.
    pub depth_scale_m: f32,
    /// Frame period, seconds.
    pub period_s: f64,
    /// The frames, in order.
    pub frames: Vec<BenchFrame>,
}

impl BenchSequence {
    /// The synthetic tabletop (12 seeded objects) seen by the nominal Kinect1 at 640x480 (lens distortion,
    /// depth noise σ = `noise_k`·z²) along a head-like sweep of `frames` poses, labels and colour in the RGB
    /// camera.
    pub fn synthetic(frames: usize, noise_k: f64, seed: u64) -> (Self, SyntheticScene) {
        let rig = robots::Kinect1Rig::nominal();
        let scene = SyntheticScene::tabletop(12, seed);
        let poses = head_sweep(frames, Point3::new(0.05, 0.1, 1.45), 0.35);
        let (ir, rgb) = (FusionCamera::new(&rig.ir), FusionCamera::new(&rig.rgb));
        let frames = poses
            .iter()
            .enumerate()
            .map(|(k, pose)| {
                let d = scene.render_with(&ir, pose);
                let c = scene.render_with(&rgb, &(pose * rig.t_ir_rgb));
                BenchFrame {
                    depth: d.depth_image(noise_k, seed.wrapping_add(k as u64)),
                    rgb: Some(c.rgb_image()),
                    labels: Some(c.label_image()),
                    truth: Some(*pose),
                    prior: None,
                }
            })
            .collect();
        let seq = Self {
            name: format!("synthetic tabletop, {} frames 640x480", poses.len()),
            setup: SensorSetup::kinect(&rig),
            depth_scale_m: 0.001,
            period_s: 1.0 / 30.0,
            frames,
        };
        (seq, scene)
    }

    /// The pipeline input of frame `k`.
    pub fn input(&self, k: usize) -> FrameInput<'_> {
        let f = &self.frames[k];
        FrameInput {
            index: k as u64,
            time_s: k as f64 * self.period_s,
            depth: &f.depth,
            depth_scale_m: self.depth_scale_m,
            rgb: f.rgb.as_ref(),
            labels: f.labels.as_ref(),
            t_world_prior: f.prior,
        }
    }
}

/// One configuration's results.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRun {
    /// Configuration name (tracking mode and options).
    pub config: String,
    /// Frames run.
    pub frames: usize,
    /// Per-stage medians over the frames after the first (the first only seeds the map), milliseconds.
    pub stage_median_ms: StageTimes,
    /// Median whole-frame time, milliseconds.
    pub frame_median_ms: f64,
    /// Mean whole-frame time, milliseconds.
    pub frame_mean_ms: f64,
    /// 1 / median frame time.
    pub frames_per_s: f64,
    /// Mean Gauss-Newton iterations per tracked frame (all levels).
    pub mean_iterations: f64,
    /// Median over tracked frames of tracking time / iterations (association + one 6x6 GN step, averaged
    /// over the levels as they run), milliseconds.
    pub track_per_iteration_ms: f64,
    /// Surfels at the end.
    pub surfels: usize,
    /// Stable surfels at the end (confidence at least the threshold).
    pub stable_surfels: usize,
    /// Largest map size reached.
    pub peak_surfels: usize,
    /// Trajectory error against the truth (first pose anchored), when the sequence has truth.
    pub ate: Option<AteReport>,
    /// Stable surfels against the true surface, when a truth function was given.
    pub surface: Option<SurfaceScore>,
    /// Per-stage medians per map-size bracket as the map grew along the sequence.
    pub by_map_size: Vec<MapSizeTimes>,
    /// Per-stage medians with the map padded to each of [`BenchOptions::padded_sizes`] (see there).
    pub padded: Vec<MapSizeTimes>,
}

/// Stage timings of the frames run at one map size.
#[derive(Clone, Debug, Serialize)]
pub struct MapSizeTimes {
    /// The map size (a bracket such as "100k-200k", or the padded size).
    pub map: String,
    /// Frames timed.
    pub frames: usize,
    /// Mean map size over those frames, surfels.
    pub mean_surfels: f64,
    /// Per-stage medians, milliseconds.
    pub stage_median_ms: StageTimes,
    /// 1 / median frame time.
    pub frames_per_s: f64,
}

fn stage_medians(times: &[StageTimes]) -> StageTimes {
    let col = |f: fn(&StageTimes) -> f64| median(&times.iter().map(f).collect::<Vec<_>>());
    StageTimes {
        filter_ms: col(|t| t.filter_ms),
        register_ms: col(|t| t.register_ms),
        pyramid_ms: col(|t| t.pyramid_ms),
        vertex_normal_ms: col(|t| t.vertex_normal_ms),
        track_ms: col(|t| t.track_ms),
        fuse_ms: col(|t| t.fuse_ms),
        fuse_update_ms: col(|t| t.fuse_update_ms),
        cleanup_ms: col(|t| t.cleanup_ms),
        predict_ms: col(|t| t.predict_ms),
        predict_pyramid_ms: col(|t| t.predict_pyramid_ms),
        total_ms: col(|t| t.total_ms),
    }
}

fn size_times(map: String, frames: &[(usize, StageTimes)]) -> MapSizeTimes {
    let times: Vec<StageTimes> = frames.iter().map(|f| f.1).collect();
    let stage_median_ms = stage_medians(&times);
    MapSizeTimes {
        map,
        frames: frames.len(),
        mean_surfels: frames.iter().map(|f| f.0 as f64).sum::<f64>() / frames.len().max(1) as f64,
        frames_per_s: 1e3 / stage_median_ms.total_ms,
        stage_median_ms,
    }
}

/// Frames replayed at each padded map size.
const PADDED_REPLAY_FRAMES: usize = 30;
/// Shift of each padding copy, metres along world x (the copies lie behind and far from every camera of the
/// sequences here: the rest of a larger room, out of view).
const PADDING_SHIFT_M: f32 = -100.0;

/// Distance to the true surface (metres) and the true label of a world point.
pub type SurfaceTruth<'a> = &'a (dyn Fn(&Point3<f64>) -> (f64, u8) + Sync);

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// Runs fusion with `params` over `seq` once (the map anchored at the first frame's truth, else its prior)
/// and summarises times, map size and accuracy.
///
/// # Errors
/// Fusion errors of the sequence's frames.
pub fn run_config(
    seq: &BenchSequence,
    params: FusionParams,
    config: &str,
    truth: Option<SurfaceTruth>,
    padded_sizes: &[usize],
) -> Result<BenchRun, FusionError> {
    let threshold = params.confidence_threshold;
    let mut fusion = Fusion::new(&seq.setup, params)?;
    if let Some(t) = seq.frames.first().and_then(|f| f.truth.or(f.prior)) {
        fusion.set_initial_pose(t);
    }
    let mut times: Vec<StageTimes> = Vec::new();
    let (mut by_size, mut iterations, mut tracked, mut peak) = (Vec::new(), 0usize, 0usize, 0usize);
    let mut per_iteration = Vec::new();
    for k in 0..seq.frames.len() {
        let r = fusion.process(&seq.input(k))?;
        peak = peak.max(r.surfels);
        if k > 0 {
            times.push(r.times);
            by_size.push((r.surfels, r.times));
        }
        if let Some(t) = r.tracking {
            iterations += t.iterations;
            tracked += 1;
            if t.iterations > 0 {
                per_iteration.push(r.times.track_ms / t.iterations as f64);
            }
        }
    }
    let stage_median_ms = stage_medians(&times);
    let frame_mean_ms = times.iter().map(|t| t.total_ms).sum::<f64>() / times.len().max(1) as f64;
    let est: Vec<Isometry3<f64>> = fusion.trajectory().iter().map(|t| t.1).collect();
    let reference: Option<Vec<Isometry3<f64>>> = seq.frames.iter().map(|f| f.truth).collect();
    let ate = reference.and_then(|r| ate(&est, &r, false));
    let surface = truth.map(|t| score_surface(fusion.map().surfels(), threshold, t));
    let mut brackets = Vec::new();
    for (lo, hi) in [(0usize, 100_000usize), (100_000, 200_000), (200_000, 300_000), (300_000, usize::MAX)] {
        let t: Vec<(usize, StageTimes)> =
            by_size.iter().filter(|(n, _)| *n >= lo && *n < hi).copied().collect();
        if !t.is_empty() {
            let name = if hi == usize::MAX {
                format!("{}k+", lo / 1000)
            } else {
                format!("{}k-{}k", lo / 1000, hi / 1000)
            };
            brackets.push(size_times(name, &t));
        }
    }
    let (surfels, stable_surfels) = (fusion.map().len(), fusion.map().count_stable(threshold));
    let padded = replay_padded(&mut fusion, seq, threshold, padded_sizes)?;
    Ok(BenchRun {
        config: config.to_string(),
        frames: seq.frames.len(),
        frame_median_ms: stage_median_ms.total_ms,
        frame_mean_ms,
        frames_per_s: 1e3 / stage_median_ms.total_ms,
        stage_median_ms,
        mean_iterations: iterations as f64 / tracked.max(1) as f64,
        track_per_iteration_ms: median(&per_iteration),
        surfels,
        stable_surfels,
        peak_surfels: peak,
        ate,
        surface,
        by_map_size: brackets,
        padded,
    })
}

/// After a run: for each size of `sizes` (ascending; those below the map's size are skipped), pads the map
/// with copies of its stable surfels moved [`PADDING_SHIFT_M`] per copy along world x (out of view of every
/// frame, so tracking and fusion results are those of the unpadded map while every per-surfel pass pays for
/// the size), then replays the sequence's last frames backwards and times them.
fn replay_padded(
    fusion: &mut Fusion,
    seq: &BenchSequence,
    threshold: f32,
    sizes: &[usize],
) -> Result<Vec<MapSizeTimes>, FusionError> {
    let n = seq.frames.len();
    if n < 2 {
        return Ok(Vec::new());
    }
    let stable: Vec<Surfel> =
        fusion.map().surfels().iter().filter(|s| s.confidence >= threshold).copied().collect();
    if stable.is_empty() {
        return Ok(Vec::new());
    }
    let replay: Vec<usize> = (0..n - 1).rev().take(PADDED_REPLAY_FRAMES).collect();
    let mut out = Vec::new();
    let mut copy = 0usize;
    for &size in sizes {
        if fusion.map().len() >= size {
            continue;
        }
        while fusion.map().len() < size {
            copy += 1;
            let dx = PADDING_SHIFT_M * copy as f32;
            let need = size - fusion.map().len();
            let batch: Vec<Surfel> = stable
                .iter()
                .take(need)
                .map(|s| Surfel { position: [s.position[0] + dx, s.position[1], s.position[2]], ..*s })
                .collect();
            fusion.extend_map(&batch);
        }
        let mut frames = Vec::new();
        for &k in &replay {
            // Frame numbers keep counting up, so the replayed frames are new frames to the map.
            let r = fusion.process(&FrameInput { index: (n + frames.len()) as u64, ..seq.input(k) })?;
            frames.push((r.surfels, r.times));
        }
        out.push(size_times(format!("{}k", size / 1000), &frames));
    }
    Ok(out)
}

/// What to run on a sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchOptions {
    /// Tracking modes to time (each with `base` otherwise).
    pub modes: Vec<TrackingMode>,
    /// Also time the label mode with the exact 2-D bilateral filter.
    pub exact_filter: bool,
    /// Also time the label mode with every level-0 pixel tracked (ElasticFusion's full resolution).
    pub full_level0: bool,
    /// Parameters of every run (the mode and the options above override theirs).
    pub base: FusionParams,
    /// Map sizes (surfels, ascending) to time after each run: the map is padded with copies of its own
    /// stable surfels placed out of view and the last frames are replayed, so the cost of a larger mapped
    /// area shows without changing what is tracked.
    pub padded_sizes: Vec<usize>,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            modes: vec![TrackingMode::Icp, TrackingMode::IcpLabel, TrackingMode::IcpRgb],
            exact_filter: false,
            full_level0: false,
            base: FusionParams::default(),
            padded_sizes: vec![100_000, 200_000, 300_000],
        }
    }
}

/// Runs every configuration of `opts` on `seq`.
///
/// # Errors
/// Fusion errors of the sequence's frames.
pub fn run_bench(
    seq: &BenchSequence,
    opts: &BenchOptions,
    truth: Option<SurfaceTruth>,
) -> Result<Vec<BenchRun>, FusionError> {
    let mut configs: Vec<(String, FusionParams)> = opts
        .modes
        .iter()
        .map(|&mode| (mode.name().to_string(), FusionParams { mode, ..opts.base.clone() }))
        .collect();
    let label = FusionParams { mode: TrackingMode::IcpLabel, ..opts.base.clone() };
    if opts.exact_filter {
        configs.push((
            "icp+label, exact 13x13 bilateral".into(),
            FusionParams { bilateral_exact: true, ..label.clone() },
        ));
    }
    if opts.full_level0 {
        configs
            .push(("icp+label, full-resolution level 0".into(), FusionParams { level0_stride: 1, ..label }));
    }
    configs
        .into_iter()
        .map(|(name, params)| run_config(seq, params, &name, truth, &opts.padded_sizes))
        .collect()
}

/// One figure of the benchmark table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BenchRow {
    /// What was measured.
    pub name: String,
    /// The figure.
    pub value: f64,
    /// Its unit.
    pub unit: &'static str,
}

/// The runs as a flat table (name, value, unit), stage split first.
pub fn rows(runs: &[BenchRun]) -> Vec<BenchRow> {
    let mut rows = Vec::new();
    let mut row = |name: String, value: f64, unit: &'static str| rows.push(BenchRow { name, value, unit });
    row("rayon threads".into(), rayon::current_num_threads() as f64, "");
    for r in runs {
        let tag = &r.config;
        let s = &r.stage_median_ms;
        row(format!("{tag}: frame time, median"), r.frame_median_ms, "ms");
        row(format!("{tag}: frame rate (1 / median)"), r.frames_per_s, "Hz");
        for (name, v) in [
            ("depth + bilateral filter", s.filter_ms),
            ("colour/label registration", s.register_ms),
            ("vertex/normal maps + pyramid", s.pyramid_ms),
            ("  of which level-0 vertex/normal maps", s.vertex_normal_ms),
            ("tracking (association + 6x6 GN)", s.track_ms),
            ("fusion (association + update + new surfels)", s.fuse_ms),
            ("  of which surfel update + new surfels", s.fuse_update_ms),
            ("clean-up (unstable surfels)", s.cleanup_ms),
            ("prediction (surfel splatting + pyramid)", s.predict_ms),
            ("  of which predicted-view pyramid", s.predict_pyramid_ms),
        ] {
            row(format!("{tag}:   {name}"), v, "ms");
        }
        row(format!("{tag}: GN iterations per frame, mean"), r.mean_iterations, "");
        row(format!("{tag}: tracking time per GN iteration, median"), r.track_per_iteration_ms, "ms");
        row(format!("{tag}: surfels at the end"), r.surfels as f64, "");
        row(format!("{tag}: stable surfels at the end"), r.stable_surfels as f64, "");
        row(format!("{tag}: peak surfels"), r.peak_surfels as f64, "");
        if let Some(a) = &r.ate {
            row(format!("{tag}: ATE RMSE"), a.rmse_m * 1e3, "mm");
        }
        if let Some(sf) = &r.surface {
            row(format!("{tag}: surface error median (stable surfels)"), sf.median_mm, "mm");
            row(format!("{tag}: label accuracy (stable surfels)"), sf.label_accuracy * 100.0, "%");
        }
        for (what, list) in [("map", &r.by_map_size), ("map padded out of view to", &r.padded)] {
            for m in list {
                let s = &m.stage_median_ms;
                let at = format!("{tag}: {what} {} surfels ({} frames)", m.map, m.frames);
                row(format!("{at}: frame time, median"), s.total_ms, "ms");
                row(format!("{at}: frame rate"), m.frames_per_s, "Hz");
                for (name, v) in [
                    ("filter", s.filter_ms),
                    ("register", s.register_ms),
                    ("pyramid", s.pyramid_ms),
                    ("track", s.track_ms),
                    ("fuse", s.fuse_ms),
                    ("clean-up", s.cleanup_ms),
                    ("predict", s.predict_ms),
                ] {
                    row(format!("{at}:   {name}"), v, "ms");
                }
            }
        }
    }
    rows
}
