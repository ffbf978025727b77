//! `dsr bench icp`: ICP and SegICP timings as a table (or `--json`):
//! - the ICP cases of `perception::registration::bench` (peer protocol, kd-tree build inside each call) with
//!   Open3D's RESULTS.md figures beside them;
//! - the single-frame estimate on synthetic engine views, per stage, cold and warm-started;
//! - SegICP on a rendered Kinect1 head sweep of the default scene (ORACLE labels and calibration: it measures
//!   registration alone): per-stage timings (crop, candidates built vs cached, coarse ICP, refinement,
//!   selection), and the pruned (warm-started from the previous frame) vs unpruned ratio on the same frames;
//! - when the peers' venv is found (or with `--open3d`, which requires it), Open3D's `registration_icp` on the
//!   very same clouds (exported as PLY), run alternately with ours round after round, and the median of the
//!   per-round ratios.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use perception::candidates::CandidateParams;
use perception::cloud::{crop_label, DepthParams, DepthProjector};
use perception::icp::{IcpMethod, IcpParams};
use perception::registration::bench::{
    case_error, case_selected, export_case, median_timings, peer_icp_params, register_case_with,
    run_icp_bench, IcpBenchCases, IcpBenchParams, IcpBenchTable, ICP_CASES,
};
use perception::registration::{pose_error, ObjectModel, PoseEstimate, SegIcp, StageTimings};
use scenes::{ObjectKind, Scene};
use serde::Serialize;

use super::median;
use crate::pipeline::capture::SimSession;

/// Arguments of `dsr bench icp`.
#[derive(Clone, Debug, Args)]
pub struct IcpBenchArgs {
    /// Trials per ICP case (a fresh pose each).
    #[arg(long, default_value_t = 20)]
    pub trials: usize,
    /// Synthetic engine views for the single-frame rows.
    #[arg(long, default_value_t = 10)]
    pub frames: usize,
    /// Rendered frames of the head sweep (0 skips the rendered section).
    #[arg(long, default_value_t = 30)]
    pub sequence: usize,
    /// Seed of every random choice (cases, scene noise).
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Require Open3D (the peers' `icp_on_ply.py`) on the same clouds, alternating with ours: an error when
    /// the peers are missing. Without it, the side-by-side runs whenever the peers' venv is found.
    #[arg(long, conflicts_with = "no_open3d")]
    pub open3d: bool,
    /// Skip the Open3D side-by-side even when the peers' venv is found.
    #[arg(long)]
    pub no_open3d: bool,
    /// Python of the peers' venv; default: $PEERS_HOME/.venv, <peers>/.venv, ~/.cache/segicp-peers/.venv.
    #[arg(long)]
    pub peer_python: Option<PathBuf>,
    /// The peers' folder (holding icp_on_ply.py); default ../shared/peers or shared/peers.
    #[arg(long)]
    pub peers_dir: Option<PathBuf>,
    /// Side-by-side rounds (each: ours `--repeat` times per variant, then Open3D `--repeat` times).
    #[arg(long, default_value_t = 5)]
    pub rounds: usize,
    /// Registrations per side and round.
    #[arg(long, default_value_t = 10)]
    pub repeat: usize,
    /// Write the clouds of the first trial of each case here (PLY + init matrix).
    #[arg(long)]
    pub export: Option<PathBuf>,
    /// Run only the ICP cases whose name contains one of these (comma-separated, e.g.
    /// `--cases "crop,150k scene"`); default: every case. The single-frame estimate rows always run.
    #[arg(long, value_delimiter = ',')]
    pub cases: Option<Vec<String>>,
    /// Side-by-side only: our ICP starts with approximate correspondences until a step moves the source by less
    /// than this (mm; `IcpParams::approximate_until_step_m`). 0 (default): the peer protocol exactly, exact
    /// correspondences in every pass, as Open3D.
    #[arg(long, default_value_t = 0.0)]
    pub coarse_step_mm: f64,
    /// Side-by-side only, with `--coarse-step-mm`: the coarse passes associate projectively where the target was
    /// rendered from a known camera (the crop case's candidate; `IcpParams::projective_coarse`), the render
    /// camera's pixel index built inside the timed call. Other cases keep the kd-tree descent.
    #[arg(long)]
    pub projective: bool,
    /// Side-by-side only, with `--coarse-step-mm`: the coarse passes use at most this many source points (an
    /// even stride; `IcpParams::coarse_max_points`). 0 (default): all.
    #[arg(long, default_value_t = 0)]
    pub coarse_max_points: usize,
    /// Side-by-side only: a target without normals (point-to-plane) gets its normals estimated as the passes
    /// first pair with its points (`IcpTarget::with_estimated_normals`: the same normals, only those used)
    /// instead of all of them up front, as Open3D does.
    #[arg(long)]
    pub lazy_normals: bool,
    /// Side-by-side only: Anderson acceleration with this history for our point-to-point rows
    /// (`IcpParams::anderson_history`; point-to-plane rows never use it). 0 (default): off.
    #[arg(long, default_value_t = 0)]
    pub anderson: usize,
    /// Side-by-side only: our fast protocol, the options above at `--coarse-step-mm 1 --projective
    /// --coarse-max-points 2500 --lazy-normals --anderson 3` (each one given explicitly wins).
    #[arg(long)]
    pub fast: bool,
    /// Print one JSON object instead of the tables.
    #[arg(long)]
    pub json: bool,
}

impl IcpBenchArgs {
    /// The arguments with `--fast` expanded into the options it stands for.
    fn expanded(&self) -> Self {
        let mut a = self.clone();
        if a.fast {
            if a.coarse_step_mm == 0.0 {
                a.coarse_step_mm = 1.0;
            }
            a.projective = true;
            a.lazy_normals = true;
            if a.coarse_max_points == 0 {
                a.coarse_max_points = 2500;
            }
            if a.anderson == 0 {
                a.anderson = 3;
            }
        }
        a
    }
}

/// Our ICP parameters in the side-by-side: the peer protocol's, plus the coarse start and (point-to-point only)
/// Anderson acceleration asked for.
fn side_by_side_params(args: &IcpBenchArgs, method: IcpMethod) -> IcpParams {
    IcpParams {
        approximate_until_step_m: args.coarse_step_mm * 1e-3,
        projective_coarse: args.projective,
        coarse_max_points: args.coarse_max_points,
        anderson_history: if method == IcpMethod::PointToPoint { args.anderson } else { 0 },
        ..peer_icp_params(method)
    }
}

/// SegICP over a rendered head sweep.
#[derive(Debug, Serialize)]
pub struct SequenceReport {
    /// Scene and what is oracle.
    pub setup: String,
    /// Frames where the engine is in view (at least 300 crop points) and so was estimated.
    pub frames: usize,
    /// Median crop points.
    pub crop_points: f64,
    /// Building the engine's model and candidates once, ms.
    pub candidates_built_ms: f64,
    /// Per frame with the cache: none (the candidates are reused), ms.
    pub candidates_cached_ms: f64,
    /// Median depth-to-points + label crop, ms.
    pub crop_ms: f64,
    /// Median stages of the cold estimate (every candidate).
    pub cold: StageTimings,
    /// Median stages of the estimate warm-started from the previous frame's (pruned).
    pub warm: StageTimings,
    /// Median crop + cold estimate, ms: the full single-frame SegICP latency.
    pub single_frame_cold_ms: f64,
    /// Median crop + warm estimate, ms.
    pub single_frame_warm_ms: f64,
    /// Median cold estimate / median warm estimate (SegICP only, the crop is common to both).
    pub pruning_speedup: f64,
    /// Total cold / total warm estimate time over the sequence.
    pub pruning_speedup_total: f64,
    /// Mean candidates registered per frame, cold and warm.
    pub candidates_tried: (f64, f64),
    /// Frames where the warm start's early exit accepted the previous pose.
    pub warm_accepted: usize,
    /// Largest difference between the warm and the cold pose over the sequence (mm, deg).
    pub max_warm_vs_cold: (f64, f64),
    /// Median error against the truth, cold and warm (mm, deg).
    pub median_error_cold: (f64, f64),
    /// Median error against the truth, warm.
    pub median_error_warm: (f64, f64),
}

/// One side-by-side row: ours and Open3D on the same clouds.
#[derive(Debug, Serialize)]
pub struct PeerRow {
    /// Case.
    pub case: String,
    /// ICP variant.
    pub method: String,
    /// Source and target points.
    pub points: (usize, usize),
    /// Ours: median over rounds of each round's median, ms.
    pub ours_ms: f64,
    /// Open3D: the same, ms (point-to-plane on a target without normals: plus its `estimate_normals`, as ours
    /// includes its own).
    pub open3d_ms: f64,
    /// Median over rounds of Open3D ms / ours ms (> 1: ours faster).
    pub speedup: f64,
    /// Ours: rotation (deg) and translation (mm) error against the truth.
    pub ours_error: (f64, f64),
    /// Open3D: the same.
    pub open3d_error: (f64, f64),
    /// Iterations (ours).
    pub ours_iterations: usize,
}

/// The whole report.
#[derive(Debug, Serialize)]
pub struct IcpBenchReport {
    /// The library table (synthetic cases).
    pub table: IcpBenchTable,
    /// The rendered sequence.
    pub sequence: Option<SequenceReport>,
    /// Open3D side by side.
    pub open3d: Option<Vec<PeerRow>>,
    /// Open3D version reported by the peer script.
    pub open3d_version: Option<String>,
    /// Our side's options in the side by side (beyond the peer protocol).
    pub side_by_side_options: SideBySideOptions,
}

/// What our side of the Open3D side by side adds to the peer protocol (`--coarse-step-mm`, `--projective`,
/// `--coarse-max-points`, `--anderson`).
#[derive(Debug, Serialize)]
pub struct SideBySideOptions {
    /// Coarse start until steps below this, mm (0: none).
    pub coarse_step_mm: f64,
    /// Projective association in the coarse start where the target has a render camera.
    pub projective: bool,
    /// At most this many source points in the coarse start (0: all).
    pub coarse_max_points: usize,
    /// Target normals (where a case has none) estimated on use.
    pub lazy_normals: bool,
    /// Anderson history on point-to-point (0: off).
    pub anderson: usize,
}

/// SegICP on `n` rendered frames of the default scene's head sweep, cold and warm-started, alternating which
/// runs first from frame to frame.
pub fn rendered_sequence(n: usize, seed: u64) -> anyhow::Result<SequenceReport> {
    let scene = Scene::resolve("oil_change").context("the default scene")?;
    let mut session = SimSession::new(&scene, seed, true)?;
    let head = session.head_poses();
    let t0 = Instant::now();
    let model = ObjectModel::for_kind(&ObjectKind::Engine, &CandidateParams::default())?;
    let candidates_built_ms = t0.elapsed().as_secs_f64() * 1e3;
    let projector = DepthProjector::from_rig(&session.device.rig);
    let est = SegIcp::default();
    let id = ObjectKind::Engine.class().id();
    let mut prev: Option<PoseEstimate> = None;
    let (mut crop_ms, mut cold_ms, mut warm_ms, mut points) = (vec![], vec![], vec![], vec![]);
    let (mut cold_t, mut warm_t) = (vec![], vec![]);
    let (mut tried, mut accepted, mut max_d) = ((0usize, 0usize), 0, (0.0f64, 0.0f64));
    let (mut ec, mut ew) = ((vec![], vec![]), (vec![], vec![]));
    for i in 0..n {
        let (pan, tilt) = head[i % head.len()];
        let (frame, truth) = session.capture(i as u64, pan, tilt);
        let t0 = Instant::now();
        let cloud = projector.points_from_depth_mm(
            &frame.depth_mm,
            Some(&truth.labels_rgb),
            &DepthParams::default(),
        )?;
        let crop = crop_label(&cloud, id);
        let c_ms = t0.elapsed().as_secs_f64() * 1e3;
        let Some(t_true) = truth
            .objects
            .iter()
            .find(|o| o.class_id == id)
            .map(|o| truth.t_world_rgb.inverse() * o.t_world_object)
        else {
            continue;
        };
        if crop.len() < 300 {
            prev = None;
            continue;
        }
        if i == 0 {
            est.estimate(&crop, &model, None)?; // warm-up (page faults, thread pool)
        }
        let run = |previous: Option<&PoseEstimate>| -> anyhow::Result<(f64, PoseEstimate)> {
            let t0 = Instant::now();
            let e = est.estimate(&crop, &model, previous)?;
            Ok((t0.elapsed().as_secs_f64() * 1e3, e))
        };
        // The previous estimate (kept in the world frame) carried into this frame by the head's motion, as the
        // pipeline does from the joint state; the camera poses are the true ones (ORACLE calibration).
        let t_world_rgb = truth.t_world_rgb;
        let here = prev
            .as_ref()
            .map(|p| PoseEstimate { t_cloud_object: t_world_rgb.inverse() * p.t_cloud_object, ..p.clone() });
        let ((tc, cold), (tw, warm)) = if i % 2 == 0 {
            let c = run(None)?;
            (c, run(here.as_ref())?)
        } else {
            let w = run(here.as_ref())?;
            (run(None)?, w)
        };
        crop_ms.push(c_ms);
        points.push(crop.len() as f64);
        cold_ms.push(tc);
        warm_ms.push(tw);
        cold_t.push(cold.diagnostics.timings);
        warm_t.push(warm.diagnostics.timings);
        tried.0 += cold.diagnostics.candidates_tried;
        tried.1 += warm.diagnostics.candidates_tried;
        accepted += warm.diagnostics.warm_accepted as usize;
        let d = pose_error(&warm.t_cloud_object, &cold.t_cloud_object, &model.symmetry);
        max_d = (max_d.0.max(d.translation_mm), max_d.1.max(d.rotation_deg));
        for (e, out) in [(&cold, &mut ec), (&warm, &mut ew)] {
            let err = pose_error(&e.t_cloud_object, &t_true, &model.symmetry);
            out.0.push(err.translation_mm);
            out.1.push(err.rotation_deg);
        }
        prev = Some(PoseEstimate { t_cloud_object: t_world_rgb * warm.t_cloud_object, ..warm });
    }
    let k = cold_ms.len();
    anyhow::ensure!(k > 0, "the engine was never in view in {n} frames");
    let total = |v: &[f64]| v.iter().sum::<f64>();
    let single = |est: &[f64]| median(crop_ms.iter().zip(est).map(|(a, b)| a + b).collect());
    Ok(SequenceReport {
        setup: format!(
            "oil_change seed {seed}, {n}-frame head sweep, noisy Kinect1; ORACLE labels and calibration (the warm \
             start's previous estimate is carried into each frame by the true head motion)"
        ),
        frames: k,
        crop_points: median(points),
        candidates_built_ms,
        candidates_cached_ms: 0.0,
        crop_ms: median(crop_ms.clone()),
        single_frame_cold_ms: single(&cold_ms),
        single_frame_warm_ms: single(&warm_ms),
        pruning_speedup: median(cold_ms.clone()) / median(warm_ms.clone()),
        pruning_speedup_total: total(&cold_ms) / total(&warm_ms),
        cold: median_timings(&cold_t),
        warm: median_timings(&warm_t),
        candidates_tried: (tried.0 as f64 / k as f64, tried.1 as f64 / k as f64),
        warm_accepted: accepted,
        max_warm_vs_cold: max_d,
        median_error_cold: (median(ec.0), median(ec.1)),
        median_error_warm: (median(ew.0), median(ew.1)),
    })
}

/// The peers' python and folder (holding `icp_on_ply.py`), when both exist.
fn find_peers(args: &IcpBenchArgs) -> Option<(PathBuf, PathBuf)> {
    super::peers::find("icp_on_ply.py", args.peers_dir.as_deref(), args.peer_python.as_deref())
}

fn matrix_pose(v: &serde_json::Value) -> Option<Isometry3<f64>> {
    let rows = v.as_array()?;
    let at = |r: usize, c: usize| rows.get(r)?.get(c)?.as_f64();
    let mut m = Matrix3::zeros();
    for r in 0..3 {
        for c in 0..3 {
            m[(r, c)] = at(r, c)?;
        }
    }
    let t = Vector3::new(at(0, 3)?, at(1, 3)?, at(2, 3)?);
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&m));
    Some(Isometry3::from_parts(Translation3::from(t), q))
}

/// Ours and Open3D alternately on the first trial of each case.
fn side_by_side(
    args: &IcpBenchArgs,
    python: &Path,
    script_dir: &Path,
    cases: &IcpBenchCases,
) -> anyhow::Result<(Vec<PeerRow>, Option<String>)> {
    let dir = match &args.export {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("dsr-bench-icp-{}", std::process::id())),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut rows = Vec::new();
    let mut version = None;
    for (name, methods) in ICP_CASES {
        if !case_selected(name, args.cases.as_deref()) {
            continue;
        }
        let Some(case) = cases.case(name).and_then(|c| c.first()) else { continue };
        let files = export_case(&dir, name, case)?;
        // Per method: per-round medians of ours and Open3D, and the last results.
        let mut ours: Vec<Vec<f64>> = vec![vec![]; methods.len()];
        let mut theirs: Vec<Vec<f64>> = vec![vec![]; methods.len()];
        let mut last_ours = vec![None; methods.len()];
        let mut last_theirs = vec![None; methods.len()];
        register_case_with(case, &side_by_side_params(args, methods[0].0), args.lazy_normals)?; // warm-up
        for _ in 0..args.rounds.max(1) {
            for (k, &(method, _)) in methods.iter().enumerate() {
                let mut t = vec![];
                for _ in 0..args.repeat.max(1) {
                    let (ms, r) =
                        register_case_with(case, &side_by_side_params(args, method), args.lazy_normals)?;
                    t.push(ms);
                    last_ours[k] = Some(r);
                }
                ours[k].push(median(t));
            }
            let repeat = args.repeat.max(1).to_string();
            let peer_args: [&OsStr; 10] = [
                files.source.as_os_str(),
                files.target.as_os_str(),
                "--init".as_ref(),
                files.init.as_os_str(),
                "--max-dist".as_ref(),
                "0.02".as_ref(),
                "--iters".as_ref(),
                "50".as_ref(),
                "--repeat".as_ref(),
                repeat.as_ref(),
            ];
            let v = super::peers::run_script(python, script_dir, "icp_on_ply.py", &peer_args)
                .with_context(|| format!("Open3D on {name}"))?;
            version = v["open3d"].as_str().map(str::to_string);
            // The script estimates the target's normals once when the PLY has none; point-to-plane needs them,
            // so its time counts them (ours estimates them inside `register_case`).
            let normals_ms = v["target_normals_ms"].as_f64().unwrap_or(0.0);
            for (k, &(method, _)) in methods.iter().enumerate() {
                let key = match method {
                    IcpMethod::PointToPlane => "point_to_plane",
                    IcpMethod::PointToPoint => "point_to_point",
                };
                let mut ms = v[key]["median_ms"].as_f64().context("icp_on_ply.py: no median_ms")?;
                if method == IcpMethod::PointToPlane {
                    ms += normals_ms;
                }
                theirs[k].push(ms);
                last_theirs[k] = matrix_pose(&v[key]["transformation"]);
            }
        }
        for (k, &(method, _)) in methods.iter().enumerate() {
            let ratios: Vec<f64> = theirs[k].iter().zip(&ours[k]).map(|(t, o)| t / o).collect();
            let r = last_ours[k].context("no result")?;
            rows.push(PeerRow {
                case: name.to_string(),
                method: format!("{method:?}"),
                points: (case.source.len(), case.target_points.len()),
                ours_ms: median(ours[k].clone()),
                open3d_ms: median(theirs[k].clone()),
                speedup: median(ratios),
                ours_error: case_error(case, &r.t_target_source),
                open3d_error: last_theirs[k].map_or((f64::NAN, f64::NAN), |t| case_error(case, &t)),
                ours_iterations: r.iterations,
            });
        }
    }
    Ok((rows, version))
}

/// Runs `dsr bench icp`.
pub fn run(args: &IcpBenchArgs) -> anyhow::Result<()> {
    let args = &args.expanded();
    let peers = if args.open3d {
        Some(find_peers(args).context(
            "--open3d: no peers found (icp_on_ply.py in ../shared/peers or --peers-dir, and a python with open3d: \
             --peer-python, $PEERS_HOME/.venv, or ~/.cache/segicp-peers/.venv from ../shared/peers/setup.sh)",
        )?)
    } else if args.no_open3d {
        None
    } else {
        find_peers(args)
    };
    let table = run_icp_bench(&IcpBenchParams {
        trials: args.trials,
        frames: args.frames,
        seed: args.seed,
        export_dir: args.export.clone(),
        cases: args.cases.clone(),
    })?;
    let sequence = if args.sequence > 0 { Some(rendered_sequence(args.sequence, args.seed)?) } else { None };
    let (open3d, open3d_version) = match &peers {
        Some((python, dir)) => {
            let cases = IcpBenchCases::build(1, 1, args.seed)?;
            let (rows, v) = side_by_side(args, python, dir, &cases)?;
            (Some(rows), v)
        }
        None => (None, None),
    };
    let side_by_side_options = SideBySideOptions {
        coarse_step_mm: args.coarse_step_mm,
        projective: args.projective,
        coarse_max_points: args.coarse_max_points,
        lazy_normals: args.lazy_normals,
        anderson: args.anderson,
    };
    let report = IcpBenchReport { table, sequence, open3d, open3d_version, side_by_side_options };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    print!("{}", report.table.to_markdown());
    println!(
        "({} threads; Open3D ms in the table are RESULTS.md figures, not this run{})",
        report.table.threads,
        if report.open3d.is_some() {
            ": see the side-by-side table below for ratios measured in this run"
        } else {
            "; --open3d measures Open3D beside ours on the same clouds"
        }
    );
    if let Some(s) = &report.sequence {
        println!("\nSegICP on rendered frames: {}", s.setup);
        println!(
            "{} frames with the engine in view, median {:.0} crop points; candidates built once in {:.1} ms, \
             cached per frame ({:.1} ms)",
            s.frames, s.crop_points, s.candidates_built_ms, s.candidates_cached_ms
        );
        println!(
            "| estimate | crop | preprocess | init | coarse ICP | refine (wall) | render* | fine ICP* | selection* | \
             SegICP total | crop + SegICP |"
        );
        println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
        for (label, t, single) in
            [("cold", &s.cold, s.single_frame_cold_ms), ("warm (pruned)", &s.warm, s.single_frame_warm_ms)]
        {
            println!(
                "| {label} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
                s.crop_ms,
                t.preprocess_ms,
                t.init_ms,
                t.coarse_ms,
                t.refine_ms,
                t.render_ms,
                t.fine_icp_ms,
                t.selection_ms,
                t.total_ms,
                single
            );
        }
        println!("(ms, medians over frames; * summed over the hypotheses refined in parallel)");
        println!(
            "pruning: {:.2}x faster (medians), {:.2}x (totals); candidates {:.1} -> {:.1} per frame; early exit in \
             {}/{} frames; warm vs cold pose at most {:.3} mm / {:.3} deg",
            s.pruning_speedup,
            s.pruning_speedup_total,
            s.candidates_tried.0,
            s.candidates_tried.1,
            s.warm_accepted,
            s.frames,
            s.max_warm_vs_cold.0,
            s.max_warm_vs_cold.1
        );
        println!(
            "median error vs truth: cold {:.2} mm {:.2} deg, warm {:.2} mm {:.2} deg",
            s.median_error_cold.0, s.median_error_cold.1, s.median_error_warm.0, s.median_error_warm.1
        );
    }
    if let Some(rows) = &report.open3d {
        println!(
            "\nOpen3D {} side by side on the same clouds ({} rounds x {} registrations each, alternating; target \
             normals estimated inside the point-to-plane time where the case has none):",
            report.open3d_version.as_deref().unwrap_or("?"),
            args.rounds,
            args.repeat
        );
        if args.coarse_step_mm > 0.0 || args.anderson > 0 {
            println!(
                "(ours: peer protocol plus a coarse start until steps < {} mm{}{}{}, Anderson acceleration with history {} \
                 on point-to-point; Open3D: its defaults)",
                args.coarse_step_mm,
                if args.projective { ", projective association into the render camera where the target has one" } else { "" },
                if args.coarse_max_points > 0 { format!(", at most {} source points", args.coarse_max_points) } else { String::new() },
                if args.lazy_normals { ", target normals estimated on use" } else { "" },
                args.anderson
            );
        }
        println!(
            "| case | method | source | target | ours ms | Open3D ms | Open3D/ours | ours err deg / mm | Open3D err deg / mm \
             | ours iters |"
        );
        println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
        for r in rows {
            println!(
                "| {} | {} | {} | {} | {:.2} | {:.2} | {:.2}x | {:.3} / {:.3} | {:.3} / {:.3} | {} |",
                r.case,
                r.method,
                r.points.0,
                r.points.1,
                r.ours_ms,
                r.open3d_ms,
                r.speedup,
                r.ours_error.0,
                r.ours_error.1,
                r.open3d_error.0,
                r.open3d_error.1,
                r.ours_iterations
            );
        }
    }
    Ok(())
}
