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

use super::{ObjectModel, PoseEstimate, RegistrationError, SegIcp, Symmetry};
use crate::candidates::{
    look_at_rotation, render_visible, sample_surface, CandidateParams, PreparedMesh, ViewCamera,
};
use crate::cloud::{write_ply_file, PointCloud};
use crate::icp::{icp, IcpMethod, IcpParams, IcpTarget, RobustKernel};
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
}

impl Default for IcpBenchParams {
    fn default() -> Self {
        Self { trials: 20, frames: 10, seed: 7, export_dir: None }
    }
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
        s
    }
}

/// Open3D figures (ms) from `../shared/peers/RESULTS.md`, same protocol and sizes, on this machine.
const O3D_20K_P2PLANE_MS: f64 = 43.0;
const O3D_20K_P2P_MS: f64 = 138.1;
const O3D_150K_P2PLANE_MS: f64 = 279.8;
const O3D_150K_P2P_MS: f64 = 884.7;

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
    let moved: Vec<Point3<f64>> = points
        .iter()
        .map(|p| {
            let q = t * p;
            Point3::new(q.x + gaussian(rng, 0.001), q.y + gaussian(rng, 0.001), q.z + gaussian(rng, 0.001))
        })
        .collect();
    let dir = random_unit(rng);
    let mut proj: Vec<f64> = moved.iter().map(|p| p.coords.dot(&dir)).collect();
    let mut sorted = proj.clone();
    let k = ((sorted.len() as f64 * 0.7) as usize).min(sorted.len() - 1);
    let (_, &mut limit, _) = sorted.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
    let keep: Vec<Point3<f64>> =
        moved.iter().zip(proj.iter_mut()).filter(|(_, d)| **d <= limit).map(|(p, _)| *p).collect();
    keep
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
    /// Target unit normals.
    pub target_normals: Vec<Vector3<f64>>,
    /// Initial `t_target_source`.
    pub init: Isometry3<f64>,
    /// True `t_target_source`.
    pub truth: Isometry3<f64>,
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
    IcpCase {
        source,
        target_points: model.0.clone(),
        target_normals: model.1.clone(),
        init: Isometry3::identity(),
        truth: truth_scene.inverse(),
    }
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
    let (pts, _) = sample_surface(part, (150_000.0f64 / 0.7).round() as usize, seed ^ (1000 + i as u64));
    let mut source = make_scene(&pts, &truth_scene, rng);
    source.truncate(150_000);
    IcpCase {
        source,
        target_points: model.0.clone(),
        target_normals: model.1.clone(),
        init: Isometry3::identity(),
        truth: truth_scene.inverse(),
    }
}

/// `20k crop vs candidate`: a noisy engine view (at most 20k points) against the engine's surface visible at
/// the true pose (2 mm spacing), starting 5° / 2 cm off.
pub fn case_crop_vs_candidate(model: &ObjectModel, mesh: &PreparedMesh, rng: &mut ChaCha8Rng) -> IcpCase {
    let (crop, t_camera_object) = synthetic_engine_crop(rng, mesh);
    let source = super::stride_cap(crop.points, 20_000);
    let cand = model.render_from(&t_camera_object, &crop.viewpoint, 0.002);
    let off = random_pose(rng, 5.0, 0.02);
    let truth = t_camera_object.inverse();
    IcpCase { source, target_points: cand.points, target_normals: cand.normals, init: off * truth, truth }
}

fn export(dir: &Path, case: &str, t: &Trial) -> Result<(), RegistrationError> {
    // File names without spaces or '>' (the case "150k scene -> 5k model" becomes "150k_scene_to_5k_model").
    let case = &case.replace(" -> ", "_to_").replace(' ', "_");
    let io = |e: crate::cloud::CloudError| RegistrationError::InvalidParameter {
        name: "export_dir",
        value: 0.0,
        why: Box::leak(e.to_string().into_boxed_str()),
    };
    std::fs::create_dir_all(dir)
        .map_err(|e| io(crate::cloud::CloudError::Io { path: dir.display().to_string(), source: e }))?;
    write_ply_file(&PointCloud::from_points(t.source.clone()), &dir.join(format!("{case}_source.ply")))
        .map_err(io)?;
    let target = PointCloud {
        normals: Some(t.target_normals.clone()),
        ..PointCloud::from_points(t.target_points.clone())
    };
    write_ply_file(&target, &dir.join(format!("{case}_target.ply"))).map_err(io)?;
    let m = t.init.to_homogeneous();
    let text: String =
        (0..4).map(|r| format!("{} {} {} {}\n", m[(r, 0)], m[(r, 1)], m[(r, 2)], m[(r, 3)])).collect();
    let path = dir.join(format!("{case}_init.txt"));
    std::fs::write(&path, text)
        .map_err(|e| io(crate::cloud::CloudError::Io { path: path.display().to_string(), source: e }))
}

fn run_icp_case(
    case: &str,
    trials: &[Trial],
    methods: &[(IcpMethod, Option<f64>)],
    export_dir: Option<&Path>,
) -> Result<Vec<IcpBenchRow>, RegistrationError> {
    if let (Some(dir), Some(t)) = (export_dir, trials.first()) {
        export(dir, case, t)?;
    }
    let mut rows = Vec::new();
    for &(method, open3d_ms) in methods {
        let params = IcpParams {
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
        };
        let (mut ms, mut it, mut re, mut te) = (vec![], vec![], vec![], vec![]);
        for (k, t) in trials.iter().enumerate() {
            let run = || -> Result<_, RegistrationError> {
                let t0 = Instant::now();
                let target = IcpTarget::new(t.target_points.clone(), Some(t.target_normals.clone()))
                    .map_err(|source| RegistrationError::Icp { object: case.into(), source })?;
                let r = icp(&t.source, &target, &t.init, &params)
                    .map_err(|source| RegistrationError::Icp { object: case.into(), source })?;
                Ok((t0.elapsed().as_secs_f64() * 1e3, r))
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

/// Runs every case and returns the table. The two peer-protocol cases use [`peer_part_mesh`], the others the
/// engine. Cases:
/// - `20k resampled`: scene (independent 20k-point surface sample, moved, noisy, cropped to ~14k) -> 20k-point
///   model with normals; point-to-plane and point-to-point (Open3D: 43.0 / 138.1 ms).
/// - `20k crop vs candidate`: a ~20k-point noisy view of the engine -> the engine's visible surface rendered at
///   the true view (a candidate at 2 mm spacing); start 5° / 2 cm off.
/// - `150k scene -> 5k model`: 150k scene points after the crop -> 5k-point model (Open3D: 279.8 / 884.7 ms).
/// - `single-frame estimate`: the full SegICP estimate on a synthetic engine view, cold and with the previous
///   estimate (pruning).
pub fn run_icp_bench(params: &IcpBenchParams) -> Result<IcpBenchTable, RegistrationError> {
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let engine = ObjectKind::Engine.mesh();
    let mesh = PreparedMesh::new("engine", &engine)
        .map_err(|source| RegistrationError::Model { object: "engine".into(), source })?;
    let export_dir = params.export_dir.as_deref();
    let trials = params.trials.max(1);
    let mut rows = Vec::new();

    let part = PreparedMesh::new("peer part", &peer_part_mesh())
        .map_err(|source| RegistrationError::Model { object: "peer part".into(), source })?;

    // 20k resampled.
    let m20 = sample_surface(&part, 20_000, params.seed ^ 1);
    let t20: Vec<Trial> =
        (0..trials).map(|i| case_20k_resampled(&part, &m20, &mut rng, params.seed, i)).collect();
    rows.extend(run_icp_case(
        "20k resampled",
        &t20,
        &[
            (IcpMethod::PointToPlane, Some(O3D_20K_P2PLANE_MS)),
            (IcpMethod::PointToPoint, Some(O3D_20K_P2P_MS)),
        ],
        export_dir,
    )?);
    drop(t20);

    // 20k crop vs candidate.
    let model = ObjectModel::new(
        "engine",
        ObjectKind::Engine.class(),
        &engine,
        Symmetry::None,
        &CandidateParams::default(),
    )?;
    let tc: Vec<Trial> = (0..trials).map(|_| case_crop_vs_candidate(&model, &mesh, &mut rng)).collect();
    rows.extend(run_icp_case(
        "20k crop vs candidate",
        &tc,
        &[(IcpMethod::PointToPlane, None), (IcpMethod::PointToPoint, None)],
        export_dir,
    )?);
    drop(tc);

    // 150k scene -> 5k model.
    let m5 = sample_surface(&part, 5_000, params.seed ^ 2);
    let t150: Vec<Trial> =
        (0..trials).map(|i| case_150k_scene(&part, &m5, &mut rng, params.seed, i)).collect();
    rows.extend(run_icp_case(
        "150k scene -> 5k model",
        &t150,
        &[
            (IcpMethod::PointToPlane, Some(O3D_150K_P2PLANE_MS)),
            (IcpMethod::PointToPoint, Some(O3D_150K_P2P_MS)),
        ],
        export_dir,
    )?);
    drop(t150);

    // Full single-frame estimate, cold and pruned around the previous estimate.
    let est = SegIcp::default();
    let frames: Vec<(PointCloud, Isometry3<f64>)> =
        (0..params.frames.max(1)).map(|_| synthetic_engine_crop(&mut rng, &mesh)).collect();
    for pruned in [false, true] {
        let (mut ms, mut re, mut te) = (vec![], vec![], vec![]);
        for (k, (crop, truth)) in frames.iter().enumerate() {
            // The previous estimate: the truth nudged by 1 mm / 0.5°, as from the last frame of a slow sequence.
            let prev = PoseEstimate::oracle(
                "engine",
                ObjectKind::Engine.class(),
                random_pose(&mut rng, 0.5, 0.001) * truth,
            );
            let go = || {
                let t0 = Instant::now();
                let e = est.estimate(crop, &model, if pruned { Some(&prev) } else { None })?;
                Ok::<_, RegistrationError>((t0.elapsed().as_secs_f64() * 1e3, e))
            };
            if k == 0 {
                go()?;
            }
            let (dt, e) = go()?;
            let (dr, dtr) = err(&e.t_cloud_object, truth);
            ms.push(dt);
            re.push(dr);
            te.push(dtr);
        }
        rows.push(IcpBenchRow {
            case: "single-frame estimate (engine)".into(),
            method: if pruned { "SegICP, pruned (previous)".into() } else { "SegICP, cold".into() },
            source_points: frames.first().map_or(0, |f| f.0.len()),
            target_points: model.candidates().len(),
            median_ms: median(&mut ms),
            iterations_median: 0.0,
            rot_err_deg_median: median(&mut re.clone()),
            rot_err_deg_max: max(&re),
            trans_err_mm_median: median(&mut te.clone()),
            trans_err_mm_max: max(&te),
            open3d_ms: None,
        });
    }
    Ok(IcpBenchTable { rows, threads: rayon::current_num_threads() })
}
