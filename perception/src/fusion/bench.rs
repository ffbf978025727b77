//! Timing of the whole pipeline on a synthetic 640x480 Kinect sequence, as a table the command line
//! (`dsr bench fusion`) can print.

use nalgebra::{Isometry3, Point3};
use serde::Serialize;

use super::camera::FusionCamera;
use super::error::FusionError;
use super::eval::{ate, score_surface};
use super::params::{FusionParams, TrackingMode};
use super::pipeline::{FrameInput, Fusion, SensorSetup};
use super::synthetic::{head_sweep, SyntheticScene};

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

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchOptions {
    /// Frames of the sweep.
    pub frames: usize,
    /// Tracking modes to time.
    pub modes: Vec<TrackingMode>,
    /// Depth noise coefficient (σ = k·z²), 1/m.
    pub noise_k: f64,
    /// Seed of scene and noise.
    pub seed: u64,
    /// Also time the exact 2-D bilateral filter.
    pub exact_filter: bool,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            frames: 90,
            modes: vec![TrackingMode::Icp, TrackingMode::IcpLabel, TrackingMode::IcpRgb],
            noise_k: 1.42e-3,
            seed: 7,
            exact_filter: true,
        }
    }
}

struct RenderedFrame {
    depth: robots::sensor::DepthImage,
    rgb: image::RgbImage,
    labels: image::GrayImage,
    truth: Isometry3<f64>,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// Renders the synthetic tabletop sweep (nominal Kinect1, 640x480, lens distortion, depth noise) and runs
/// fusion on it once per mode, returning per-frame times (median over frames after the first), frame
/// rate, stage split, map size, ATE and surface error, and the frame time per map-size bracket.
///
/// # Errors
/// Fusion errors (none expected on the synthetic data).
pub fn run_bench(opts: &BenchOptions) -> Result<Vec<BenchRow>, FusionError> {
    let rig = robots::Kinect1Rig::nominal();
    let scene = SyntheticScene::tabletop(12, opts.seed);
    let poses = head_sweep(opts.frames, Point3::new(0.05, 0.1, 1.45), 0.35);
    let (ir, rgb) = (FusionCamera::new(&rig.ir), FusionCamera::new(&rig.rgb));
    let frames: Vec<RenderedFrame> = poses
        .iter()
        .enumerate()
        .map(|(k, pose)| {
            let d = scene.render_with(&ir, pose);
            let c = scene.render_with(&rgb, &(pose * rig.t_ir_rgb));
            RenderedFrame {
                depth: d.depth_image(opts.noise_k, opts.seed.wrapping_add(k as u64)),
                rgb: c.rgb_image(),
                labels: c.label_image(),
                truth: *pose,
            }
        })
        .collect();
    let mut rows = Vec::new();
    let mut row = |name: String, value: f64, unit: &'static str| rows.push(BenchRow { name, value, unit });
    let mut configs: Vec<(TrackingMode, bool)> = opts.modes.iter().map(|&m| (m, false)).collect();
    if opts.exact_filter {
        configs.push((TrackingMode::IcpLabel, true));
    }
    let threads = rayon::current_num_threads() as f64;
    row("rayon threads".into(), threads, "");
    for (mode, exact) in configs {
        let params = FusionParams { mode, bilateral_exact: exact, ..FusionParams::default() };
        let mut fusion = Fusion::new(&SensorSetup::kinect(&rig), params)?;
        fusion.set_initial_pose(frames[0].truth);
        let (mut total, mut prep, mut trk, mut fuse, mut pred) = (vec![], vec![], vec![], vec![], vec![]);
        let mut by_size: Vec<(usize, f64)> = Vec::new();
        for (k, f) in frames.iter().enumerate() {
            let r = fusion.process(&FrameInput {
                index: k as u64,
                time_s: k as f64 / 30.0,
                depth: &f.depth,
                depth_scale_m: 0.001,
                rgb: Some(&f.rgb),
                labels: Some(&f.labels),
                t_world_prior: None,
            })?;
            if k > 0 {
                total.push(r.times.total_ms);
                prep.push(r.times.prepare_ms);
                trk.push(r.times.track_ms);
                fuse.push(r.times.fuse_ms);
                pred.push(r.times.predict_ms);
                by_size.push((r.surfels, r.times.total_ms));
            }
        }
        let tag = format!("{}{}", mode.name(), if exact { ", exact 13x13 bilateral" } else { "" });
        let med = median(&mut total.clone());
        row(format!("{tag}: frame time, median"), med, "ms");
        row(format!("{tag}: frame rate (1 / median)"), 1e3 / med, "Hz");
        row(format!("{tag}:   prepare (depth, filter, registration, pyramid)"), median(&mut prep), "ms");
        row(format!("{tag}:   tracking"), median(&mut trk), "ms");
        row(format!("{tag}:   fusion + clean-up"), median(&mut fuse), "ms");
        row(format!("{tag}:   prediction"), median(&mut pred), "ms");
        row(format!("{tag}: surfels at the end"), fusion.map().len() as f64, "");
        let est: Vec<Isometry3<f64>> = fusion.trajectory().iter().map(|t| t.1).collect();
        let truth: Vec<Isometry3<f64>> = frames.iter().map(|f| f.truth).collect();
        if let Some(a) = ate(&est, &truth, false) {
            row(format!("{tag}: ATE RMSE"), a.rmse_m * 1e3, "mm");
        }
        let s = score_surface(fusion.map().surfels(), fusion.params().confidence_threshold, |p| {
            scene.nearest_surface(p)
        });
        row(format!("{tag}: surface error median (stable surfels)"), s.median_mm, "mm");
        for (lo, hi) in
            [(0usize, 100_000usize), (100_000, 200_000), (200_000, 300_000), (300_000, usize::MAX)]
        {
            let mut t: Vec<f64> = by_size.iter().filter(|(n, _)| *n >= lo && *n < hi).map(|x| x.1).collect();
            if !t.is_empty() {
                let hi_s = if hi == usize::MAX { "+".to_string() } else { format!("-{}k", hi / 1000) };
                row(
                    format!("{tag}: frame time, map {}k{hi_s} surfels ({} frames)", lo / 1000, t.len()),
                    median(&mut t),
                    "ms",
                );
            }
        }
    }
    Ok(rows)
}
