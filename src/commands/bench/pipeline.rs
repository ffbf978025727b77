//! `dsr bench pipeline`: per-stage timings of the whole loop in one run, on the default scene's head sweep:
//! render (noisy Kinect1 capture), segment (the CNN: pure-Rust interpreter, or ONNX Runtime with
//! `--segmenter ort` in a build with the `ort` feature), fuse (surfel fusion of the frame),
//! map extraction, crop, candidates (built once, then cached), ICP (SegICP on one frame and on the fused map),
//! an IK step (differential IK QP) and a physics step (rapier, 1 kHz); then the frame rate of the SegICP-DSR
//! perception loop (segment + fuse + crop + register on the map) and of the single-frame SegICP loop
//! (crop + register), against the paper's 10 Hz bar. The stages are timed in the product's sweep
//! (`pipeline::sweep`, as `dsr demo` and the experiments run it) in its sequential schedule; the same sweep then
//! runs pipelined (the next frame's capture and segmentation beside this frame's SegICP, fusion and map
//! registration) on the same frames from a fresh map, for its throughput and to check that every frame's
//! estimates are bit-identical to the sequential run's.
//!
//! Calibration is the true device (ORACLE, reported as such): the bench times stages, not calibration quality.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, ValueEnum};
use nalgebra::Isometry3;
use perception::segmentation::{Backend, CnnSegmenter, PureRustBackend};
use scenes::Scene;
use serde::Serialize;
use sim::physics::setup::world_from_scene;
use sim::physics::{PhysicsParams, PhysicsWorld};

use super::median;
use crate::pipeline::capture::SimSession;
use crate::pipeline::estimate::{CameraBelief, LabelSource, ObjectEstimate, Perceiver};
use crate::pipeline::sweep::{
    sweep_fusion_params, FrameRequest, FrameSource, RecordedFrames, Schedule, StageTimes, Sweep,
};

/// Arguments of `dsr bench pipeline`.
#[derive(Debug, Args)]
pub struct PipelineBenchArgs {
    /// Frames of the head sweep (the first is a warm-up and not counted).
    #[arg(long, default_value_t = 12)]
    pub frames: usize,
    /// Scene seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The segmentation model.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/models/segnet.onnx"))]
    pub model: PathBuf,
    /// The inference engine of the segmentation network: the pure-Rust interpreter, or ONNX Runtime (needs a
    /// build with `--features ort` and `ORT_DYLIB_PATH`, see README).
    #[arg(long, value_enum, default_value_t = SegmenterEngine::Rust)]
    pub segmenter: SegmenterEngine,
    /// ONNX Runtime intra-op threads (`--segmenter ort` only; 1 is faster than 2 on the shared 2-core machine,
    /// where ORT's spinning worker competes with the loop's rayon threads).
    #[arg(long, default_value_t = 1)]
    pub ort_threads: usize,
    /// Flip averaging in the CNN (it also segments each frame mirrored; twice the inference time).
    #[arg(long)]
    pub flip_average: bool,
    /// Diff-IK steps timed.
    #[arg(long, default_value_t = 300)]
    pub ik_calls: usize,
    /// Physics steps timed (per run; 3 runs, the median is reported).
    #[arg(long, default_value_t = 500)]
    pub physics_steps: u64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Which engine runs the segmentation network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SegmenterEngine {
    /// The pure-Rust ONNX interpreter (perception::segmentation::onnx).
    Rust,
    /// ONNX Runtime, loaded from `ORT_DYLIB_PATH` (feature `ort`).
    Ort,
}

/// The loaded network on the chosen engine.
// One value per bench run: the size difference between the engines does not matter.
#[allow(clippy::large_enum_variant)]
enum Cnn {
    Rust(CnnSegmenter<PureRustBackend>),
    #[cfg(feature = "ort")]
    Ort(CnnSegmenter<perception::segmentation::OrtBackend>),
}

impl Cnn {
    fn load(args: &PipelineBenchArgs) -> anyhow::Result<Self> {
        let what = || format!("loading the segmentation model {}", args.model.display());
        match args.segmenter {
            SegmenterEngine::Rust => Ok(Cnn::Rust(
                CnnSegmenter::load(&args.model).with_context(what)?.with_flip_average(args.flip_average),
            )),
            #[cfg(feature = "ort")]
            SegmenterEngine::Ort => Ok(Cnn::Ort(
                perception::segmentation::OrtBackend::load(&args.model, None, args.ort_threads)
                    .with_context(what)?
                    .with_flip_average(args.flip_average),
            )),
            #[cfg(not(feature = "ort"))]
            SegmenterEngine::Ort => anyhow::bail!(
                "--segmenter ort needs a build with the `ort` feature (cargo build --release --features ort) \
                 and ORT_DYLIB_PATH set to libonnxruntime (README, tools/ort/install.sh)"
            ),
        }
    }

    fn engine(&self) -> String {
        let (engine, flip) = match self {
            Cnn::Rust(c) => ("pure Rust".to_string(), c.flip_average()),
            #[cfg(feature = "ort")]
            Cnn::Ort(c) => {
                (format!("ONNX Runtime, {} intra-op threads", c.backend().threads()), c.flip_average())
            }
        };
        if flip {
            format!("{engine}, flip-averaged")
        } else {
            engine
        }
    }

    /// [`sweep`] sequential, then pipelined, on this engine, from the simulator; then SegICP-DSR alone,
    /// pipelined, on the same frames captured beforehand (the robot's loop: no simulator rendering, no
    /// single-frame baseline beside it).
    fn sweeps(
        &mut self,
        scene: &Scene,
        seed: u64,
        perceiver: &Perceiver,
        frames: usize,
    ) -> anyhow::Result<[Vec<BenchFrame>; 3]> {
        match self {
            Cnn::Rust(c) => three_sweeps(c, scene, seed, perceiver, frames),
            #[cfg(feature = "ort")]
            Cnn::Ort(c) => three_sweeps(c, scene, seed, perceiver, frames),
        }
    }
}

/// [`Cnn::sweeps`] on one engine.
fn three_sweeps<B: Backend + Send>(
    cnn: &mut CnnSegmenter<B>,
    scene: &Scene,
    seed: u64,
    perceiver: &Perceiver,
    frames: usize,
) -> anyhow::Result<[Vec<BenchFrame>; 3]> {
    let mut session = SimSession::new(scene, seed, true)?;
    let plan = FrameRequest::plan(&session.head_poses(), 0, frames);
    let mut recorded = RecordedFrames::capture(&mut session, &plan)?;
    let mut from_sim = |schedule| {
        let mut session = SimSession::new(scene, seed, true)?;
        sweep(cnn, &mut session, perceiver, &plan, schedule, true)
    };
    let sequential = from_sim(Schedule::Sequential)?;
    let pipelined = from_sim(Schedule::Pipelined)?;
    let alone = sweep(cnn, &mut recorded, perceiver, &plan, Schedule::Pipelined, false)?;
    Ok([sequential, pipelined, alone])
}

/// One stage's timing.
#[derive(Debug, Serialize)]
pub struct Stage {
    /// Stage name.
    pub name: String,
    /// Median per frame (or per call / step, see `unit`), ms.
    pub median_ms: f64,
    /// What one unit is.
    pub unit: String,
    /// Whether it is part of the SegICP-DSR perception loop.
    pub in_dsr_loop: bool,
}

/// The report.
#[derive(Debug, Serialize)]
pub struct PipelineBench {
    /// Scene, frames, what is oracle.
    pub setup: String,
    /// Rayon threads.
    pub threads: usize,
    /// Stages.
    pub stages: Vec<Stage>,
    /// Median wall time of one SegICP-DSR perception loop iteration (segment + fuse + map extraction + crop +
    /// register on the map, all tracked objects), ms.
    pub dsr_loop_ms: f64,
    /// 1000 / `dsr_loop_ms`.
    pub dsr_loop_hz: f64,
    /// The same loop without segmentation (labels given), Hz: what the rest of the loop allows.
    pub dsr_loop_without_segmentation_hz: f64,
    /// Median wall time of one frame of the whole sequential sweep (render + segment + SegICP + fuse + map
    /// extraction + register on the map), ms.
    pub sweep_sequential_ms: f64,
    /// Median wall time of one frame of the pipelined sweep, ms: the next frame's render + segmentation beside
    /// this frame's SegICP + fuse + map extraction + register (as a sensor and segmentation node and a mapping
    /// node would run on the robot), on the same frames from a fresh map. Its rate is the sweep's throughput;
    /// `dsr_loop_ms` stays each frame's latency from image to estimate.
    pub sweep_pipelined_ms: f64,
    /// 1000 / `sweep_pipelined_ms`.
    pub sweep_pipelined_hz: f64,
    /// Whether the pipelined run gave every frame the same estimates (SegICP and SegICP-DSR, every object) as
    /// the sequential one, bit for bit.
    pub pipelined_same_estimates: bool,
    /// Median wall time per frame of the SegICP-DSR loop alone, pipelined, on the same frames captured
    /// beforehand (the robot's loop: the next frame's segmentation beside this frame's fusion, map extraction
    /// and registration; no rendering, no single-frame SegICP), ms. Its rate is the loop's throughput;
    /// `dsr_loop_ms` is each frame's latency.
    pub dsr_loop_pipelined_ms: f64,
    /// 1000 / `dsr_loop_pipelined_ms`.
    pub dsr_loop_pipelined_hz: f64,
    /// Whether that run's map estimates equal the sequential sweep's, bit for bit.
    pub dsr_loop_pipelined_same_estimates: bool,
    /// Median wall time of single-frame SegICP per frame (crop + register, all tracked objects, warm-started
    /// from the previous frame), ms.
    pub segicp_loop_ms: f64,
    /// The stage that takes the largest share of the SegICP-DSR loop.
    pub dominant_stage: String,
    /// Its share of the loop (0..1).
    pub dominant_share: f64,
}

fn ms_since(t0: Instant) -> f64 {
    t0.elapsed().as_secs_f64() * 1e3
}

/// Crop and ICP (SegICP total) ms summed over the objects of one registration pass (the objects run in
/// parallel, so the sums can exceed the pass's wall time; the loop rates use wall times).
fn split(estimates: &[ObjectEstimate]) -> (f64, f64) {
    let mut crop = 0.0;
    let mut icp = 0.0;
    for e in estimates {
        let seg = e.estimate.as_ref().map_or(0.0, |x| x.diagnostics.timings.total_ms);
        icp += seg;
        crop += (e.ms - seg).max(0.0);
    }
    (crop, icp)
}

/// What the bench keeps of one frame of a sweep: stage times, the crop / ICP splits of both registration
/// passes, and every object's estimate from both methods.
struct BenchFrame {
    times: StageTimes,
    frame_split: (f64, f64),
    map_split: (f64, f64),
    estimates: Vec<Option<Isometry3<f64>>>,
}

/// The product's sweep (`pipeline::sweep`) over `plan` from `source`, with a fresh map, in `schedule`, with or
/// without single-frame SegICP beside SegICP-DSR.
fn sweep<B: Backend + Send, S: FrameSource>(
    cnn: &mut CnnSegmenter<B>,
    source: &mut S,
    perceiver: &Perceiver,
    plan: &[FrameRequest],
    schedule: Schedule,
    single_frame: bool,
) -> anyhow::Result<Vec<BenchFrame>> {
    // The same fusion settings as the robot's looks (demo, experiments).
    let mut sweep = Sweep::new(perceiver, sweep_fusion_params(), schedule)?;
    if !single_frame {
        sweep = sweep.without_single_frame();
    }
    (0..plan.len())
        .map(|i| {
            let f = sweep.step(source, perceiver, Some(&mut *cnn), plan, i)?;
            let estimates =
                f.single.iter().chain(&f.fused).map(|e| e.t_world_object.as_ref().ok().copied()).collect();
            Ok(BenchFrame {
                times: f.times,
                frame_split: split(&f.single),
                map_split: split(&f.fused),
                estimates,
            })
        })
        .collect()
}

/// Runs the benchmark.
pub fn bench(args: &PipelineBenchArgs) -> anyhow::Result<PipelineBench> {
    anyhow::ensure!(args.frames >= 2, "--frames must be at least 2 (the first is a warm-up)");
    let scene = Scene::resolve("oil_change").context("the default scene")?;
    let session = SimSession::new(&scene, args.seed, true)?;
    let mut cnn = Cnn::load(args)?;
    let camera = CameraBelief::oracle(&session.device);
    let t0 = Instant::now();
    let perceiver = Perceiver::with_camera(&camera, LabelSource::Cnn, session.inst.robot.t_world_base)?;
    let candidates_ms = ms_since(t0);
    let n_obj = perceiver.models.len();
    let names = [
        "render",
        "segment",
        "fuse",
        "map extract",
        "crop (frame)",
        "ICP (frame)",
        "crop (map)",
        "ICP (map)",
    ];
    let [sequential, pipelined, dsr_pipelined] = cnn.sweeps(&scene, args.seed, &perceiver, args.frames)?;
    // The first frame is a warm-up: page faults, thread pool, an empty map.
    let mut t: Vec<Vec<f64>> = vec![vec![]; names.len()];
    for f in &sequential[1..] {
        let st = &f.times;
        // The depth-to-points pass is part of the frame's crop.
        let (crop_f, icp_f) = (f.frame_split.0 + st.points_ms, f.frame_split.1);
        let (crop_m, icp_m) = f.map_split;
        for (k, v) in [st.render_ms, st.segment_ms, st.fuse_ms, st.extract_ms, crop_f, icp_f, crop_m, icp_m]
            .into_iter()
            .enumerate()
        {
            t[k].push(v);
        }
    }
    let per_frame = |frames: &[BenchFrame], f: fn(&StageTimes) -> f64| -> Vec<f64> {
        frames[1..].iter().map(|x| f(&x.times)).collect()
    };
    let dsr_loop = per_frame(&sequential, |t| t.segment_ms + t.fuse_ms + t.fused_ms);
    let dsr_no_seg = per_frame(&sequential, |t| t.fuse_ms + t.fused_ms);
    let segicp_loop = per_frame(&sequential, |t| t.single_ms);
    let sweep_sequential = per_frame(&sequential, |t| t.frame_ms);
    let sweep_pipelined = per_frame(&pipelined, |t| t.frame_ms);
    let same = sequential.len() == pipelined.len()
        && sequential.iter().zip(&pipelined).all(|(a, b)| a.estimates == b.estimates);
    // SegICP-DSR alone gives the sequential sweep's map estimates (the last `n_obj` of each frame's).
    let dsr_loop_pipelined = per_frame(&dsr_pipelined, |t| t.frame_ms);
    let dsr_same = sequential.len() == dsr_pipelined.len()
        && sequential
            .iter()
            .zip(&dsr_pipelined)
            .all(|(a, b)| a.estimates[a.estimates.len().saturating_sub(n_obj)..] == b.estimates[..]);
    let mut stages: Vec<Stage> = names
        .iter()
        .zip(&t)
        .map(|(name, v)| Stage {
            name: name.to_string(),
            median_ms: median(v.clone()),
            unit: "frame".into(),
            in_dsr_loop: !matches!(*name, "render" | "crop (frame)" | "ICP (frame)"),
        })
        .collect();
    stages.push(Stage {
        name: "candidates (build, once)".into(),
        median_ms: candidates_ms,
        unit: format!("once for {n_obj} objects; cached afterwards (0 per frame)"),
        in_dsr_loop: false,
    });
    let ik = planning::bench::bench_diffik_reference(args.ik_calls.max(1), 5)?;
    stages.push(Stage {
        name: "IK step (diff-IK QP)".into(),
        median_ms: ik.median_us * 1e-3,
        unit: "step".into(),
        in_dsr_loop: false,
    });
    let spec = world_from_scene(&session.sys, &session.inst, &[0.0, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0])?;
    let mut world = PhysicsWorld::new(&spec, PhysicsParams::default())?;
    let phys = sim::physics::bench::measure(&mut world, args.physics_steps.max(1), 3)?;
    stages.push(Stage {
        name: "physics step (rapier, 1 kHz)".into(),
        median_ms: phys.us_per_step * 1e-3,
        unit: "step".into(),
        in_dsr_loop: false,
    });
    let dsr_loop_ms = median(dsr_loop);
    let (dominant, share) = stages
        .iter()
        .filter(|s| s.in_dsr_loop)
        .map(|s| (s.name.clone(), s.median_ms / dsr_loop_ms.max(1e-9)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or_default();
    Ok(PipelineBench {
        setup: format!(
            "oil_change seed {}, {} frames of the head sweep (first not counted), CNN labels ({}), ORACLE \
             calibration, {} tracked objects",
            args.seed,
            args.frames,
            cnn.engine(),
            n_obj
        ),
        threads: rayon::current_num_threads(),
        stages,
        dsr_loop_ms,
        dsr_loop_hz: 1e3 / dsr_loop_ms.max(1e-9),
        dsr_loop_without_segmentation_hz: 1e3 / median(dsr_no_seg).max(1e-9),
        sweep_sequential_ms: median(sweep_sequential),
        sweep_pipelined_ms: median(sweep_pipelined.clone()),
        sweep_pipelined_hz: 1e3 / median(sweep_pipelined).max(1e-9),
        pipelined_same_estimates: same,
        dsr_loop_pipelined_ms: median(dsr_loop_pipelined.clone()),
        dsr_loop_pipelined_hz: 1e3 / median(dsr_loop_pipelined).max(1e-9),
        dsr_loop_pipelined_same_estimates: dsr_same,
        segicp_loop_ms: median(segicp_loop),
        dominant_stage: dominant,
        dominant_share: share,
    })
}

/// Runs `dsr bench pipeline`.
pub fn run(args: &PipelineBenchArgs) -> anyhow::Result<()> {
    let b = bench(args)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&b)?);
        return Ok(());
    }
    println!("{}", b.setup);
    println!("| stage | median ms | per | in SegICP-DSR loop |");
    println!("| --- | --- | --- | --- |");
    for s in &b.stages {
        println!(
            "| {} | {:.3} | {} | {} |",
            s.name,
            s.median_ms,
            s.unit,
            if s.in_dsr_loop { "yes" } else { "" }
        );
    }
    println!(
        "SegICP-DSR perception loop (segment + fuse + map extract + crop + register): {:.1} ms = {:.2} Hz \
         (bar: 10 Hz) — {}; dominated by {} ({:.0} %); without segmentation {:.2} Hz",
        b.dsr_loop_ms,
        b.dsr_loop_hz,
        if b.dsr_loop_hz >= 10.0 { "MET" } else { "NOT met" },
        b.dominant_stage,
        100.0 * b.dominant_share,
        b.dsr_loop_without_segmentation_hz
    );
    println!(
        "whole sweep (render + segment + SegICP + fuse + register on the map) per frame: sequential {:.1} ms; \
         pipelined (next frame's render + segmentation beside this frame's SegICP + fuse + register, fresh map, \
         same frames) {:.1} ms = {:.2} Hz throughput (ratio {:.2}); same estimates as sequential: {}",
        b.sweep_sequential_ms,
        b.sweep_pipelined_ms,
        b.sweep_pipelined_hz,
        b.sweep_pipelined_ms / b.sweep_sequential_ms.max(1e-9),
        if b.pipelined_same_estimates { "yes" } else { "NO" }
    );
    println!(
        "SegICP-DSR loop alone, pipelined (next frame's segmentation beside this frame's fuse + map extract + \
         register; frames captured beforehand, no single-frame SegICP): {:.1} ms = {:.2} Hz throughput (bar: \
         10 Hz) — {}; same map estimates as sequential: {}",
        b.dsr_loop_pipelined_ms,
        b.dsr_loop_pipelined_hz,
        if b.dsr_loop_pipelined_hz >= 10.0 { "MET" } else { "NOT met" },
        if b.dsr_loop_pipelined_same_estimates { "yes" } else { "NO" }
    );
    println!(
        "single-frame SegICP (depth to points + crop + register, all objects, warm-started): {:.1} ms/frame",
        b.segicp_loop_ms
    );
    println!("({} threads)", b.threads);
    Ok(())
}
