//! ICP and single-frame estimate benchmarks, as a library call (for `dsr bench icp` and the criterion bench).
//!
//! The `20k resampled` and `150k scene -> 5k model` cases follow the peer protocol of
//! `../shared/peers/bench_icp.py` (Open3D's `registration_icp`) on the peers' machine part: each trial draws a true pose of exactly 5° about a random
//! axis and 2 cm along a random direction, adds isotropic Gaussian noise of 1 mm per axis to the scene, crops
//! it to 70 % of its points by a random plane (one-sided, like self-occlusion), and starts ICP at the identity
//! with a 2 cm correspondence gate, at most 50 iterations and Open3D's stop (inlier fraction and RMSE both
//! changing by less than 1e-6). Timings include
//! building the target kd-tree, as Open3D does inside every call. Every cloud can be exported as PLY (with the
//! initial pose as a 4x4 text file) so the peers' `icp_on_ply.py` runs on the very same data.

use super::{ObjectModel, PoseEstimate, RegistrationError, SegIcp, StageTimings, Symmetry};
use crate::candidates::{
    look_at_rotation, render_visible, sample_surface, CandidateParams, PreparedMesh, ViewCamera,
};
use crate::cloud::{estimate_normals, write_ply_file, NormalParams, PointCloud};
use crate::icp::{icp, IcpError, IcpMethod, IcpParams, IcpResult, IcpTarget, ProjectiveView, RobustKernel};
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenes::objects::ObjectKind;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What to run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IcpBenchParams {
    /// Trials per ICP case (fresh pose each). Default 20.
    pub trials: usize,
    /// Frames for the single-frame estimate case. Default 10.
    pub frames: usize,
    /// Seed of every random choice.
    pub seed: u64,
    /// When set, the first trial's clouds of each case are written there as PLY (`<case>_source.ply`,
    /// `<case>_target.ply`, `<case>_init.txt`).
    pub export_dir: Option<PathBuf>,
    /// When set, only the ICP cases whose name contains one of these strings run (see [`ICP_CASES`]); the
    /// single-frame estimate rows always run. Default: every case.
    pub cases: Option<Vec<String>>,
}

impl Default for IcpBenchParams {
    fn default() -> Self {
        Self { trials: 20, frames: 10, seed: 7, export_dir: None, cases: None }
    }
}

/// True when the case `name` is selected by `filter` (none: every case; else some entry is a substring).
pub fn case_selected(name: &str, filter: Option<&[String]>) -> bool {
    filter.is_none_or(|f| f.iter().any(|s| name.contains(s.as_str())))
}

/// One line of the table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IcpBenchRow {
    /// Case name.
    pub case: String,
    /// ICP variant or estimator mode.
    pub method: String,
    /// Source (moved) points.
    pub source_points: usize,
    /// Target points.
    pub target_points: usize,
    /// Median wall time per call, milliseconds.
    pub median_ms: f64,
    /// Median iterations per call.
    pub iterations_median: f64,
    /// Median / max rotation error, degrees.
    pub rot_err_deg_median: f64,
    /// Maximum rotation error, degrees.
    pub rot_err_deg_max: f64,
    /// Median translation error, millimetres.
    pub trans_err_mm_median: f64,
    /// Maximum translation error, millimetres.
    pub trans_err_mm_max: f64,
    /// Open3D's figure for the same protocol and sizes from `../shared/peers/RESULTS.md` (their part mesh, this
    /// machine), milliseconds, when there is one.
    pub open3d_ms: Option<f64>,
    /// Median stage timings, for the single-frame estimate rows.
    pub stages: Option<StageTimings>,
}

impl IcpBenchRow {
    /// Open3D time / this time (> 1: faster than Open3D).
    pub fn speedup_vs_open3d(&self) -> Option<f64> {
        self.open3d_ms.map(|o| o / self.median_ms)
    }
}

/// The benchmark table.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IcpBenchTable {
    /// Rows, in run order.
    pub rows: Vec<IcpBenchRow>,
    /// Rayon threads used.
    pub threads: usize,
    /// Synthetic frames of the single-frame estimate rows.
    pub frames: usize,
    /// Building the engine's candidate set once (render every view, kd-trees), ms; every estimate after that
    /// reuses it (the per-frame cost of cached candidates is nil).
    pub engine_build_ms: f64,
    /// Median cold estimate time / median warm-started (pruned) estimate time.
    pub pruning_speedup: Option<f64>,
}

impl IcpBenchTable {
    /// The table as GitHub markdown.
    pub fn to_markdown(&self) -> String {
        let mut s = String::from(
            "| case | method | source | target | ms (median) | iters | rot err deg med (max) | trans err mm med (max) | Open3D ms | speed-up |\n\
             | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        );
        for r in &self.rows {
            let o3d = r.open3d_ms.map_or("-".into(), |v| format!("{v:.1}"));
            let sp = r.speedup_vs_open3d().map_or("-".into(), |v| format!("{v:.1}x"));
            s.push_str(&format!(
                "| {} | {} | {} | {} | {:.2} | {:.1} | {:.3} ({:.3}) | {:.3} ({:.3}) | {} | {} |\n",
                r.case,
                r.method,
                r.source_points,
                r.target_points,
                r.median_ms,
                r.iterations_median,
                r.rot_err_deg_median,
                r.rot_err_deg_max,
                r.trans_err_mm_median,
                r.trans_err_mm_max,
                o3d,
                sp
            ));
        }
        let staged: Vec<&IcpBenchRow> = self.rows.iter().filter(|r| r.stages.is_some()).collect();
        if !staged.is_empty() {
            s.push_str(
                "\n| estimate | preprocess | init | coarse ICP | refine (wall) | render* | fine ICP* | selection* | total |\n\
                 | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
            );
            for r in staged {
                let t = r.stages.unwrap_or_default();
                s.push_str(&format!(
                    "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |\n",
                    r.method,
                    t.preprocess_ms,
                    t.init_ms,
                    t.coarse_ms,
                    t.refine_ms,
                    t.render_ms,
                    t.fine_icp_ms,
                    t.selection_ms,
                    t.total_ms
                ));
            }
            s.push_str("\n(ms, medians over frames; * summed over the hypotheses refined in parallel)\n");
        }
        if let Some(x) = self.pruning_speedup {
            s.push_str(&format!("\npruning / warm start: {x:.2}x faster than cold (medians, same frames)\n"));
        }
        s.push_str(&format!(
            "engine candidates: built once in {:.1} ms, then cached (reused by every frame)\n",
            self.engine_build_ms
        ));
        s
    }
}

/// Open3D figures (ms) from `../shared/peers/RESULTS.md`, same protocol and sizes, on this machine.
const O3D_20K_P2PLANE_MS: f64 = 43.0;
const O3D_20K_P2P_MS: f64 = 138.1;
const O3D_150K_P2PLANE_MS: f64 = 279.8;
const O3D_150K_P2P_MS: f64 = 884.7;
const O3D_CAND_150K_P2PLANE_MS: f64 = 80.1;
const O3D_CAND_150K_P2P_MS: f64 = 114.7;
/// Open3D's normal estimation on the 150k scene (radius 1 cm, 30 neighbours).
const O3D_150K_NORMALS_MS: f64 = 453.4;

fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
        let n = v.norm();
        if n > 1e-3 && n <= 0.5 {
            return v / n;
        }
    }
}

/// Exactly `deg` degrees about a random axis and `m` metres along a random direction.
pub fn random_pose(rng: &mut ChaCha8Rng, deg: f64, m: f64) -> Isometry3<f64> {
    let axis = Unit::new_normalize(random_unit(rng));
    Isometry3::from_parts(
        Translation3::from(random_unit(rng) * m),
        UnitQuaternion::from_axis_angle(&axis, deg.to_radians()),
    )
}

fn gaussian(rng: &mut ChaCha8Rng, sigma: f64) -> f64 {
    // Box-Muller; enough for benchmark noise.
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Scene points: `points` moved by `t`, 1 mm noise, the 70 % below a random plane kept.
fn make_scene(points: &[Point3<f64>], t: &Isometry3<f64>, rng: &mut ChaCha8Rng) -> Vec<Point3<f64>> {
    make_scene_seen(points, t, rng).0
}

/// The 70 % of `points` with the smallest projection on `dir` (the side a viewer along `dir` sees).
fn keep_seen(points: &[Point3<f64>], dir: &Vector3<f64>) -> Vec<usize> {
    let proj: Vec<f64> = points.iter().map(|p| p.coords.dot(dir)).collect();
    let mut sorted = proj.clone();
    let k = ((sorted.len() as f64 * 0.7) as usize).min(sorted.len() - 1);
    let (_, &mut limit, _) = sorted.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
    (0..points.len()).filter(|&i| proj[i] <= limit).collect()
}

/// [`make_scene`] and the viewing direction of its crop.
fn make_scene_seen(
    points: &[Point3<f64>],
    t: &Isometry3<f64>,
    rng: &mut ChaCha8Rng,
) -> (Vec<Point3<f64>>, Vector3<f64>) {
    let moved: Vec<Point3<f64>> = points
        .iter()
        .map(|p| {
            let q = t * p;
            Point3::new(q.x + gaussian(rng, 0.001), q.y + gaussian(rng, 0.001), q.z + gaussian(rng, 0.001))
        })
        .collect();
    let dir = random_unit(rng);
    (keep_seen(&moved, &dir).into_iter().map(|i| moved[i]).collect(), dir)
}

fn err(t: &Isometry3<f64>, truth: &Isometry3<f64>) -> (f64, f64) {
    let d = truth.inverse() * t;
    (d.rotation.angle().to_degrees(), (t.translation.vector - truth.translation.vector).norm() * 1e3)
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn max(v: &[f64]) -> f64 {
    v.iter().cloned().fold(0.0, f64::max)
}

/// One registration problem of the bench: move `source` onto the target (points with normals), starting at
/// `init`; `truth` is the `t_target_source` ICP should return.
#[derive(Clone, Debug)]
pub struct IcpCase {
    /// Source (moved) points.
    pub source: Vec<Point3<f64>>,
    /// Target points.
    pub target_points: Vec<Point3<f64>>,
    /// Target unit normals; empty when the target is a raw scene whose normals point-to-plane must estimate
    /// first ([`estimate_normals`], radius 1 cm, at most 30 neighbours, as the peers), inside the timed call.
    pub target_normals: Vec<Vector3<f64>>,
    /// Initial `t_target_source`.
    pub init: Isometry3<f64>,
    /// True `t_target_source`.
    pub truth: Isometry3<f64>,
    /// The camera the target was rendered from, when it was (ray-cast model surfaces): what projective
    /// association ([`IcpParams::projective_coarse`]) looks the correspondences up in. Open3D gets no such
    /// thing (a PLY cloud).
    pub target_view: Option<ProjectiveView>,
}

type Trial = IcpCase;

/// Peer protocol, `20k resampled`: trial `i` of an independent 20k-point sample of `part`, moved, noisy and
/// cropped, against the 20k-point model `(m, n)`.
pub fn case_20k_resampled(
    part: &PreparedMesh,
    model: &(Vec<Point3<f64>>, Vec<Vector3<f64>>),
    rng: &mut ChaCha8Rng,
    seed: u64,
    i: usize,
) -> IcpCase {
    let truth_scene = random_pose(rng, 5.0, 0.02);
    let (pts, _) = sample_surface(part, 20_000, seed ^ (100 + i as u64));
    let source = make_scene(&pts, &truth_scene, rng);
    scene_onto_model(source, model, &truth_scene)
}

/// The scene-to-model cases: `source` (the scene, posed at `truth_scene`) onto the model `(points, normals)`
/// from the identity.
fn scene_onto_model(
    source: Vec<Point3<f64>>,
    model: &(Vec<Point3<f64>>, Vec<Vector3<f64>>),
    truth_scene: &Isometry3<f64>,
) -> IcpCase {
    IcpCase {
        source,
        target_points: model.0.clone(),
        target_normals: model.1.clone(),
        init: Isometry3::identity(),
        truth: truth_scene.inverse(),
        target_view: None,
    }
}

/// The dense scenes' surface sample: enough points on `part` that 150k remain after the 70 % view cut.
fn dense_sample(part: &PreparedMesh, seed: u64) -> Vec<Point3<f64>> {
    sample_surface(part, (150_000.0f64 / 0.7).round() as usize, seed).0
}

/// Peer protocol, `150k scene -> 5k model`: trial `i`.
pub fn case_150k_scene(
    part: &PreparedMesh,
    model: &(Vec<Point3<f64>>, Vec<Vector3<f64>>),
    rng: &mut ChaCha8Rng,
    seed: u64,
    i: usize,
) -> IcpCase {
    let truth_scene = random_pose(rng, 5.0, 0.02);
    let pts = dense_sample(part, seed ^ (1000 + i as u64));
    let mut source = make_scene(&pts, &truth_scene, rng);
    source.truncate(150_000);
    scene_onto_model(source, model, &truth_scene)
}

/// Peer protocol, `5k candidate -> 150k scene` (SegICP's direction on a dense scene): trial `i`. The source is
/// the side of the 5k-point model seen at the initial (identity) pose, the 70 % cut by the scene's own viewing
/// plane (as `bench_icp.py`), the target the 150k-point scene *without* normals: point-to-plane estimates them
/// inside the timed call, as Open3D must.
pub fn case_candidate_to_150k_scene(
    part: &PreparedMesh,
    model: &(Vec<Point3<f64>>, Vec<Vector3<f64>>),
    rng: &mut ChaCha8Rng,
    seed: u64,
    i: usize,
) -> IcpCase {
    let truth_scene = random_pose(rng, 5.0, 0.02);
    let pts = dense_sample(part, seed ^ (2000 + i as u64));
    let (mut target, dir) = make_scene_seen(&pts, &truth_scene, rng);
    target.truncate(150_000);
    let source = keep_seen(&model.0, &dir).into_iter().map(|k| model.0[k]).collect();
    IcpCase {
        source,
        target_points: target,
        target_normals: vec![],
        init: Isometry3::identity(),
        truth: truth_scene,
        target_view: None,
    }
}

/// `20k crop vs candidate`: a noisy engine view (at most 20k points) against the engine's surface visible at
/// the true pose (2 mm spacing), starting 5° / 2 cm off.
pub fn case_crop_vs_candidate(model: &ObjectModel, mesh: &PreparedMesh, rng: &mut ChaCha8Rng) -> IcpCase {
    let (crop, t_camera_object) = synthetic_engine_crop(rng, mesh);
    let source = super::stride_cap(crop.points, 20_000);
    let (cand, view) = model.render_from_view(&t_camera_object, &crop.viewpoint, 0.002);
    let off = random_pose(rng, 5.0, 0.02);
    let truth = t_camera_object.inverse();
    IcpCase {
        source,
        target_points: cand.points,
        target_normals: cand.normals,
        init: off * truth,
        truth,
        target_view: Some(view),
    }
}

/// The PLY files of one exported case.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExportedCase {
    /// Source cloud (points only).
    pub source: PathBuf,
    /// Target cloud with normals.
    pub target: PathBuf,
    /// Initial `t_target_source`, a 4x4 row-major text matrix.
    pub init: PathBuf,
}

/// A case name as a file stem: no spaces or '>' ("150k scene -> 5k model" becomes "150k_scene_to_5k_model").
pub fn case_file_stem(case: &str) -> String {
    case.replace(" -> ", "_to_").replace(' ', "_")
}

/// Writes `t` as `<dir>/<stem>_source.ply`, `<stem>_target.ply` (with normals, when the case has them) and `<stem>_init.txt`, the
/// inputs of the peers' `icp_on_ply.py`.
pub fn export_case(dir: &Path, case: &str, t: &IcpCase) -> Result<ExportedCase, RegistrationError> {
    let case = &case_file_stem(case);
    let files = ExportedCase {
        source: dir.join(format!("{case}_source.ply")),
        target: dir.join(format!("{case}_target.ply")),
        init: dir.join(format!("{case}_init.txt")),
    };
    let io = |e: crate::cloud::CloudError| RegistrationError::InvalidParameter {
        name: "export_dir",
        value: 0.0,
        why: Box::leak(e.to_string().into_boxed_str()),
    };
    std::fs::create_dir_all(dir)
        .map_err(|e| io(crate::cloud::CloudError::Io { path: dir.display().to_string(), source: e }))?;
    write_ply_file(&PointCloud::from_points(t.source.clone()), &files.source).map_err(io)?;
    let target = PointCloud {
        normals: (!t.target_normals.is_empty()).then(|| t.target_normals.clone()),
        ..PointCloud::from_points(t.target_points.clone())
    };
    write_ply_file(&target, &files.target).map_err(io)?;
    let m = t.init.to_homogeneous();
    let text: String =
        (0..4).map(|r| format!("{} {} {} {}\n", m[(r, 0)], m[(r, 1)], m[(r, 2)], m[(r, 3)])).collect();
    std::fs::write(&files.init, text).map_err(|e| {
        io(crate::cloud::CloudError::Io { path: files.init.display().to_string(), source: e })
    })?;
    Ok(files)
}

/// The peer protocol's ICP parameters (`bench_icp.py`, Open3D's `registration_icp` defaults): `method`, 2 cm
/// gate, at most 50 iterations, stop when the inlier fraction and the inlier RMSE both change by less than
/// 1e-6, no step test, no trimming, plain least squares, exact nearest neighbours.
pub fn peer_icp_params(method: IcpMethod) -> IcpParams {
    IcpParams {
        method,
        max_correspondence_m: 0.02,
        max_iterations: 50,
        min_fraction_change: 1e-6,
        min_rmse_change_m: 1e-6,
        min_step_m: 0.0,
        min_step_rad: 0.0,
        trim_fraction: 0.0,
        robust: RobustKernel::None,
        approximate_nearest: false,
        approximate_until_step_m: 0.0,
        projective_coarse: false,
        coarse_max_points: 0,
        anderson_history: 0,
        rotation_axis_source: None,
    }
}

/// One registration of `case` with the peer parameters of `method`, timed the way Open3D is: the target's
/// kd-tree is built inside the call; so are the target's normals when point-to-plane needs them and the case
/// has none (Open3D's time for those is its `estimate_normals` plus its ICP). Returns (milliseconds, result).
pub fn register_case(case: &IcpCase, method: IcpMethod) -> Result<(f64, IcpResult), IcpError> {
    register_case_with(case, &peer_icp_params(method), false)
}

/// [`register_case`] with other ICP parameters (e.g. the peer protocol's plus a coarse start or Anderson
/// acceleration), timed the same way. `lazy_normals`: a target without normals gets its normals estimated as
/// the passes first pair with its points ([`IcpTarget::with_estimated_normals`], the same normals as
/// [`estimate_normals`] gives those points) instead of all of them up front.
pub fn register_case_with(
    case: &IcpCase,
    params: &IcpParams,
    lazy_normals: bool,
) -> Result<(f64, IcpResult), IcpError> {
    let method = params.method;
    let t0 = Instant::now();
    let cloud_err = |e: crate::cloud::CloudError| IcpError::InvalidParameter {
        name: "target normals",
        value: 0.0,
        why: Box::leak(e.to_string().into_boxed_str()),
    };
    let mut target = if !case.target_normals.is_empty() {
        IcpTarget::new(case.target_points.clone(), Some(case.target_normals.clone()))?
    } else if method == IcpMethod::PointToPlane {
        let cloud = PointCloud::from_points(case.target_points.clone());
        if lazy_normals {
            IcpTarget::with_estimated_normals(cloud.points, &NormalParams::default(), cloud.viewpoint.origin)?
        } else {
            let normals = estimate_normals(&cloud, &NormalParams::default()).map_err(cloud_err)?;
            IcpTarget::new(cloud.points, Some(normals))?
        }
    } else {
        IcpTarget::new(case.target_points.clone(), None)?
    };
    if let (true, Some(view)) = (params.projective_coarse, &case.target_view) {
        // Indexing the render camera's pixels is part of the timed call, as the kd-tree is.
        target = target.with_view(view)?;
    }
    let r = icp(&case.source, &target, &case.init, params)?;
    Ok((t0.elapsed().as_secs_f64() * 1e3, r))
}

/// (rotation error degrees, translation error millimetres) of an ICP result `t` against the case's truth.
pub fn case_error(case: &IcpCase, t: &Isometry3<f64>) -> (f64, f64) {
    err(t, &case.truth)
}

fn run_icp_case(
    case: &str,
    trials: &[Trial],
    methods: &[(IcpMethod, Option<f64>)],
    export_dir: Option<&Path>,
) -> Result<Vec<IcpBenchRow>, RegistrationError> {
    if let (Some(dir), Some(t)) = (export_dir, trials.first()) {
        export_case(dir, case, t)?;
    }
    let mut rows = Vec::new();
    for &(method, open3d_ms) in methods {
        let (mut ms, mut it, mut re, mut te) = (vec![], vec![], vec![], vec![]);
        for (k, t) in trials.iter().enumerate() {
            let run = || {
                register_case(t, method)
                    .map_err(|source| RegistrationError::Icp { object: case.into(), source })
            };
            if k == 0 {
                run()?; // warm-up (page faults, thread pool)
            }
            let (dt, r) = run()?;
            let (dr, dtr) = err(&r.t_target_source, &t.truth);
            ms.push(dt);
            it.push(r.iterations as f64);
            re.push(dr);
            te.push(dtr);
        }
        rows.push(IcpBenchRow {
            case: case.to_string(),
            method: format!("{method:?}"),
            source_points: trials.first().map_or(0, |t| t.source.len()),
            target_points: trials.first().map_or(0, |t| t.target_points.len()),
            median_ms: median(&mut ms),
            iterations_median: median(&mut it),
            rot_err_deg_median: median(&mut re.clone()),
            rot_err_deg_max: max(&re),
            trans_err_mm_median: median(&mut te.clone()),
            trans_err_mm_max: max(&te),
            open3d_ms,
            stages: None,
        });
    }
    Ok(rows)
}

/// The peers' asymmetric "machine part" (`../shared/peers/_shapes.py`, same dimensions): a 0.12 x 0.08 x 0.06 m
/// block centred on the origin, a cylinder (r 0.025 m, h 0.08 m) centred at (0.03, 0.01, 0.07), a sphere
/// (r 0.03 m) at (-0.07, 0.03, 0.02) and a 0.01 x 0.06 x 0.04 m fin from (0.06, -0.05, -0.01). Pieces are
/// concatenated, not unioned, as there.
pub fn peer_part_mesh() -> scenes::TriMesh {
    use scenes::primitives::{cuboid, cylinder, sphere};
    let at = |x: f64, y: f64, z: f64| Isometry3::translation(x, y, z);
    let mut m = cuboid(Vector3::new(0.12, 0.08, 0.06));
    m.append(&cylinder(0.025, 0.08, 64).transformed(&at(0.03, 0.01, 0.07)));
    m.append(&sphere(0.03, 80, 40).transformed(&at(-0.07, 0.03, 0.02)));
    m.append(&cuboid(Vector3::new(0.01, 0.06, 0.04)).transformed(&at(0.065, -0.02, 0.01)));
    m
}

/// The engine seen by a 640x480, f = 525 px camera from 1 m, as the bench's stand-in for a sensor crop: points
/// in the camera frame with Kinect-like noise along the ray (σ = 1.42e-3 · z² m), and the true
/// `t_camera_object`.
pub fn synthetic_engine_crop(rng: &mut ChaCha8Rng, mesh: &PreparedMesh) -> (PointCloud, Isometry3<f64>) {
    let yaw = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let t_world_object =
        Isometry3::new(Vector3::new(0.8, rng.random_range(-0.2..0.2), 0.72), Vector3::z() * yaw);
    let eye = Point3::new(0.0, 0.1, 1.45);
    let r = look_at_rotation(&(Point3::new(0.8, 0.0, 0.75) - eye), &Vector3::z());
    let t_world_camera =
        Isometry3::from_parts(Translation3::from(eye.coords), UnitQuaternion::from_rotation_matrix(&r));
    let t_camera_object = t_world_camera.inverse() * t_world_object;
    let cam = ViewCamera { width: 640, height: 480, focal_px: 525.0 };
    let s = render_visible(mesh, &t_camera_object.inverse(), &cam);
    let points = s
        .points
        .iter()
        .map(|p| {
            let q = t_camera_object * p;
            let n = gaussian(rng, 1.42e-3 * q.z * q.z);
            q + q.coords.normalize() * n
        })
        .collect();
    (PointCloud::from_points(points), t_camera_object)
}

/// The clouds of every case, built once (seeded): what [`run_icp_bench`] times and what the criterion bench
/// (`perception/benches/icp.rs`) and `dsr bench icp` reuse.
pub struct IcpBenchCases {
    /// `20k resampled` (peer part): scene (independent 20k-point surface sample, moved, noisy, cropped to ~14k)
    /// -> 20k-point model with normals.
    pub resampled_20k: Vec<IcpCase>,
    /// `20k crop vs candidate`: a ~20k-point noisy view of the engine -> the engine's visible surface rendered at
    /// the true view (2 mm spacing), start 5° / 2 cm off.
    pub crop_vs_candidate: Vec<IcpCase>,
    /// `150k scene -> 5k model` (peer part): 150k scene points after the crop -> 5k-point model.
    pub scene_150k: Vec<IcpCase>,
    /// `5k candidate -> 150k scene` (peer part): the model's side seen at the start -> the 150k-point scene,
    /// whose normals point-to-plane estimates inside the call.
    pub candidate_to_scene_150k: Vec<IcpCase>,
    /// The engine model with its cached candidates.
    pub engine: ObjectModel,
    /// Wall time of building `engine` (mesh preparation + rendering every candidate + their kd-trees), ms.
    pub engine_build_ms: f64,
    /// Synthetic engine crops for the single-frame estimate, with the true `t_camera_object`.
    pub frames: Vec<(PointCloud, Isometry3<f64>)>,
}

/// An ICP method timed on a case, with Open3D's RESULTS.md figure for it (ms) when the peers have one.
pub type IcpVariant = (IcpMethod, Option<f64>);

/// Case names with the ICP variants timed on them and Open3D's RESULTS.md figure for each (when the peers have
/// the same protocol and sizes).
pub const ICP_CASES: [(&str, [IcpVariant; 2]); 4] = [
    (
        "20k resampled",
        [
            (IcpMethod::PointToPlane, Some(O3D_20K_P2PLANE_MS)),
            (IcpMethod::PointToPoint, Some(O3D_20K_P2P_MS)),
        ],
    ),
    ("20k crop vs candidate", [(IcpMethod::PointToPlane, None), (IcpMethod::PointToPoint, None)]),
    (
        "150k scene -> 5k model",
        [
            (IcpMethod::PointToPlane, Some(O3D_150K_P2PLANE_MS)),
            (IcpMethod::PointToPoint, Some(O3D_150K_P2P_MS)),
        ],
    ),
    (
        "5k candidate -> 150k scene",
        [
            (IcpMethod::PointToPlane, Some(O3D_CAND_150K_P2PLANE_MS + O3D_150K_NORMALS_MS)),
            (IcpMethod::PointToPoint, Some(O3D_CAND_150K_P2P_MS)),
        ],
    ),
];

impl IcpBenchCases {
    /// Builds `trials` trials of each ICP case and `frames` single-frame crops from `seed`.
    pub fn build(trials: usize, frames: usize, seed: u64) -> Result<Self, RegistrationError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let model_err = |object: &str| {
            let object = object.to_string();
            move |source| RegistrationError::Model { object: object.clone(), source }
        };
        let engine_mesh = ObjectKind::Engine.mesh();
        let mesh = PreparedMesh::new("engine", &engine_mesh).map_err(model_err("engine"))?;
        let part = PreparedMesh::new("peer part", &peer_part_mesh()).map_err(model_err("peer part"))?;
        let trials = trials.max(1);
        let m20 = sample_surface(&part, 20_000, seed ^ 1);
        let resampled_20k = (0..trials).map(|i| case_20k_resampled(&part, &m20, &mut rng, seed, i)).collect();
        let t0 = Instant::now();
        let engine = ObjectModel::new(
            "engine",
            ObjectKind::Engine.class(),
            &engine_mesh,
            Symmetry::None,
            &CandidateParams::default(),
        )?;
        let engine_build_ms = t0.elapsed().as_secs_f64() * 1e3;
        let crop_vs_candidate =
            (0..trials).map(|_| case_crop_vs_candidate(&engine, &mesh, &mut rng)).collect();
        let m5 = sample_surface(&part, 5_000, seed ^ 2);
        let scene_150k = (0..trials).map(|i| case_150k_scene(&part, &m5, &mut rng, seed, i)).collect();
        let candidate_to_scene_150k =
            (0..trials).map(|i| case_candidate_to_150k_scene(&part, &m5, &mut rng, seed, i)).collect();
        let frames = (0..frames.max(1)).map(|_| synthetic_engine_crop(&mut rng, &mesh)).collect();
        Ok(Self {
            resampled_20k,
            crop_vs_candidate,
            scene_150k,
            candidate_to_scene_150k,
            engine,
            engine_build_ms,
            frames,
        })
    }

    /// The trials of the case named `name` (one of [`ICP_CASES`]).
    pub fn case(&self, name: &str) -> Option<&[IcpCase]> {
        match name {
            "20k resampled" => Some(&self.resampled_20k),
            "20k crop vs candidate" => Some(&self.crop_vs_candidate),
            "150k scene -> 5k model" => Some(&self.scene_150k),
            "5k candidate -> 150k scene" => Some(&self.candidate_to_scene_150k),
            _ => None,
        }
    }
}

/// Medians of stage timings over several estimates.
pub fn median_timings(all: &[StageTimings]) -> StageTimings {
    let m = |f: fn(&StageTimings) -> f64| median(&mut all.iter().map(f).collect::<Vec<_>>());
    StageTimings {
        preprocess_ms: m(|t| t.preprocess_ms),
        init_ms: m(|t| t.init_ms),
        coarse_ms: m(|t| t.coarse_ms),
        refine_ms: m(|t| t.refine_ms),
        render_ms: m(|t| t.render_ms),
        fine_icp_ms: m(|t| t.fine_icp_ms),
        selection_ms: m(|t| t.selection_ms),
        total_ms: m(|t| t.total_ms),
    }
}

/// Runs every case and returns the table. The three peer-protocol cases use [`peer_part_mesh`], the other the
/// engine ([`IcpBenchCases`] describes them; Open3D's figures: 43.0 / 138.1 ms for `20k resampled`, 279.8 /
/// 884.7 ms for `150k scene -> 5k model`, 80.1 + 453.4 (normals) / 114.7 ms for `5k candidate -> 150k scene`). Then the full SegICP estimate on synthetic engine views, cold and
/// warm-started from the previous estimate (the truth nudged by 1 mm / 0.5°, as from the last frame of a slow
/// sequence), run alternately frame by frame so that machine load hits both alike.
pub fn run_icp_bench(params: &IcpBenchParams) -> Result<IcpBenchTable, RegistrationError> {
    let cases = IcpBenchCases::build(params.trials, params.frames, params.seed)?;
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed ^ 0x5eed);
    let mut rows = Vec::new();
    for (name, methods) in ICP_CASES {
        if !case_selected(name, params.cases.as_deref()) {
            continue;
        }
        let trials = cases.case(name).unwrap_or_default();
        rows.extend(run_icp_case(name, trials, &methods, params.export_dir.as_deref())?);
    }

    let est = SegIcp::default();
    let model = &cases.engine;
    let n = cases.frames.len();
    let (mut ms, mut re, mut te, mut st) =
        ([vec![], vec![]], [vec![], vec![]], [vec![], vec![]], [vec![], vec![]]);
    for (k, (crop, truth)) in cases.frames.iter().enumerate() {
        let prev = PoseEstimate::oracle(
            "engine",
            ObjectKind::Engine.class(),
            random_pose(&mut rng, 0.5, 0.001) * truth,
        );
        for (slot, previous) in [None, Some(&prev)].into_iter().enumerate() {
            if k == 0 {
                est.estimate(crop, model, previous)?; // warm-up
            }
            let t0 = Instant::now();
            let e = est.estimate(crop, model, previous)?;
            ms[slot].push(t0.elapsed().as_secs_f64() * 1e3);
            let (dr, dtr) = err(&e.t_cloud_object, truth);
            re[slot].push(dr);
            te[slot].push(dtr);
            st[slot].push(e.diagnostics.timings);
        }
    }
    for slot in 0..2 {
        rows.push(IcpBenchRow {
            case: "single-frame estimate (engine)".into(),
            method: if slot == 1 { "SegICP, warm (previous)".into() } else { "SegICP, cold".into() },
            source_points: cases.frames.first().map_or(0, |f| f.0.len()),
            target_points: model.candidates().len(),
            median_ms: median(&mut ms[slot]),
            iterations_median: 0.0,
            rot_err_deg_median: median(&mut re[slot].clone()),
            rot_err_deg_max: max(&re[slot]),
            trans_err_mm_median: median(&mut te[slot].clone()),
            trans_err_mm_max: max(&te[slot]),
            open3d_ms: None,
            stages: Some(median_timings(&st[slot])),
        });
    }
    let k = rows.len();
    let pruning_speedup = Some(rows[k - 2].median_ms / rows[k - 1].median_ms);
    Ok(IcpBenchTable {
        rows,
        threads: rayon::current_num_threads(),
        frames: n,
        engine_build_ms: cases.engine_build_ms,
        pruning_speedup,
    })
}
