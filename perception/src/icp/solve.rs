//! The ICP loop.

use super::{IcpError, IcpMethod, IcpParams, IcpResult, IcpTarget};
use nalgebra::{
    Isometry3, Matrix3, Matrix6, Point3, Rotation3, SymmetricEigen, Translation3, UnitQuaternion, Vector3,
    Vector6,
};
use rayon::prelude::*;

/// Below this many source points a pass runs on one thread: splitting a pass of a few thousand points saves
/// well under a millisecond, while handing it to pool threads costs their wake-up, which on a loaded machine
/// can exceed the pass itself (SegICP's fine stage, ~2.5k points, ran 2-4x slower split than whole).
const PAR_MIN: usize = 8192;

/// Sources of at least this many points are reordered along a Morton curve before ICP (below, the sort costs
/// more than it saves).
const MORTON_MIN: usize = 4096;

/// Spreads the low 21 bits of `v` to every third bit.
#[inline]
fn spread3(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | x << 32) & 0x001f_0000_0000_ffff;
    x = (x | x << 16) & 0x001f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// `points` in Morton order of their positions quantised to 2^21 steps over their bounding box (ties by index:
/// deterministic).
fn morton_sorted(points: &[Point3<f64>]) -> Vec<Point3<f64>> {
    let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
    for p in points {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    let scale = (hi - lo).map(|e| if e > 0.0 { 2_097_151.0 / e } else { 0.0 });
    let mut keys: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let c = (p.coords - lo).component_mul(&scale);
            let k = spread3(c.x as u64) | spread3(c.y as u64) << 1 | spread3(c.z as u64) << 2;
            (k, i as u32)
        })
        .collect();
    keys.sort_unstable();
    keys.iter().map(|&(_, i)| points[i as usize]).collect()
}

/// Inlier statistics of a pose, over the source points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// Source points whose nearest target point is within the gate.
    pub inliers: usize,
    /// `inliers` / number of source points.
    pub inlier_fraction: f64,
    /// RMS point-to-point distance of the inliers, metres (0 when there are none).
    pub inlier_rmse_m: f64,
}

/// Nearest target point of every source point at `t_target_source`: `(target index, squared distance)`,
/// or `None` beyond the gate.
fn correspond(
    source: &[Point3<f64>],
    target: &IcpTarget,
    t_target_source: &Isometry3<f64>,
    max_d2: f64,
    approximate: bool,
) -> Vec<Option<(u32, f64)>> {
    let one = |s: &Point3<f64>| {
        let p = t_target_source * s;
        let hit = if approximate {
            target.nearest_approx_within(&p, max_d2)
        } else {
            target.nearest_within(&p, max_d2)
        };
        hit.map(|(j, d2)| (j as u32, d2))
    };
    if source.len() >= PAR_MIN {
        source.par_iter().with_min_len(PAR_MIN / 2).map(one).collect()
    } else {
        source.iter().map(one).collect()
    }
}

fn stats(pairs: &[Option<(u32, f64)>]) -> Evaluation {
    let (mut n, mut s) = (0usize, 0.0);
    for (_, d2) in pairs.iter().flatten() {
        n += 1;
        s += d2;
    }
    Evaluation {
        inliers: n,
        inlier_fraction: if pairs.is_empty() { 0.0 } else { n as f64 / pairs.len() as f64 },
        inlier_rmse_m: if n > 0 { (s / n as f64).sqrt() } else { 0.0 },
    }
}

/// Inlier statistics of `source` (moved by `t_target_source`) against `target` with a gate of
/// `max_correspondence_m` metres.
pub fn evaluate(
    source: &[Point3<f64>],
    target: &IcpTarget,
    t_target_source: &Isometry3<f64>,
    max_correspondence_m: f64,
) -> Evaluation {
    let max_d2 = max_correspondence_m * max_correspondence_m;
    // Counts and sums only: no per-point buffer.
    let chunk = |pts: &[Point3<f64>]| {
        let (mut n, mut s) = (0usize, 0.0);
        for p in pts {
            if let Some((_, d2)) = target.nearest_within(&(t_target_source * p), max_d2) {
                n += 1;
                s += d2;
            }
        }
        (n, s)
    };
    let (n, s) = if source.len() >= PAR_MIN {
        source.par_chunks(PAR_MIN / 2).map(chunk).reduce(|| (0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1))
    } else {
        chunk(source)
    };
    Evaluation {
        inliers: n,
        inlier_fraction: if source.is_empty() { 0.0 } else { n as f64 / source.len() as f64 },
        inlier_rmse_m: if n > 0 { (s / n as f64).sqrt() } else { 0.0 },
    }
}

fn check(source: &[Point3<f64>], target: &IcpTarget, params: &IcpParams) -> Result<(), IcpError> {
    if source.is_empty() {
        return Err(IcpError::EmptySource);
    }
    if let Some(i) = source.iter().position(|p| !p.coords.iter().all(|c| c.is_finite())) {
        return Err(IcpError::NonFinite { which: "source", index: i });
    }
    if params.method == IcpMethod::PointToPlane && target.normals().is_none() {
        return Err(IcpError::MissingNormals);
    }
    let bad = |name, value: f64, why| Err(IcpError::InvalidParameter { name, value, why });
    if !(params.max_correspondence_m > 0.0 && params.max_correspondence_m.is_finite()) {
        return bad("max_correspondence_m", params.max_correspondence_m, "must be positive and finite");
    }
    if !(0.0..1.0).contains(&params.trim_fraction) {
        return bad("trim_fraction", params.trim_fraction, "must be in [0, 1)");
    }
    Ok(())
}

/// Sums for one Gauss-Newton or Kabsch step, plus the inlier statistics of the pass.
#[derive(Clone)]
struct Sums {
    h: Matrix6<f64>,
    g: Vector6<f64>,
    w: f64,
    p: Vector3<f64>,
    q: Vector3<f64>,
    pq: Matrix3<f64>,
    /// Correspondences used in the step.
    n: usize,
    /// Inliers (within the gate) and their summed squared distance, before trimming.
    inliers: usize,
    sum_d2: f64,
}

impl Sums {
    fn zero() -> Self {
        Self {
            h: Matrix6::zeros(),
            g: Vector6::zeros(),
            w: 0.0,
            p: Vector3::zeros(),
            q: Vector3::zeros(),
            pq: Matrix3::zeros(),
            n: 0,
            inliers: 0,
            sum_d2: 0.0,
        }
    }

    fn merge(mut self, o: Sums) -> Sums {
        self.h += o.h;
        self.g += o.g;
        self.w += o.w;
        self.p += o.p;
        self.q += o.q;
        self.pq += o.pq;
        self.n += o.n;
        self.inliers += o.inliers;
        self.sum_d2 += o.sum_d2;
        self
    }

    /// Adds one correspondence: moved source point `p`, target point `q` with normal `n`, squared distance
    /// `d2`, linearised about `c`.
    #[inline]
    fn push(
        &mut self,
        params: &IcpParams,
        p: &Point3<f64>,
        q: &Point3<f64>,
        n: &Vector3<f64>,
        d2: f64,
        c: &Point3<f64>,
    ) {
        match params.method {
            IcpMethod::PointToPlane => {
                let r = n.dot(&(p - q));
                let w = params.robust.weight(r);
                if w <= 0.0 {
                    return;
                }
                let a = (p - c).cross(n);
                let jac = Vector6::new(a.x, a.y, a.z, n.x, n.y, n.z);
                // Rank-one update of the upper triangle only; mirrored once per step.
                for j in 0..6 {
                    let wj = w * jac[j];
                    for i in 0..=j {
                        self.h[(i, j)] += wj * jac[i];
                    }
                    self.g[j] += wj * r;
                }
            }
            IcpMethod::PointToPoint => {
                let w = params.robust.weight(d2.sqrt());
                if w <= 0.0 {
                    return;
                }
                let (pc, qc) = (p - c, q - c);
                self.w += w;
                self.p += pc * w;
                self.q += qc * w;
                self.pq += pc * qc.transpose() * w;
            }
        }
        self.n += 1;
    }

    fn mirror(&mut self) {
        for j in 0..6 {
            for i in 0..j {
                self.h[(j, i)] = self.h[(i, j)];
            }
        }
    }

    fn evaluation(&self, total: usize) -> Evaluation {
        Evaluation {
            inliers: self.inliers,
            inlier_fraction: if total == 0 { 0.0 } else { self.inliers as f64 / total as f64 },
            inlier_rmse_m: if self.inliers > 0 { (self.sum_d2 / self.inliers as f64).sqrt() } else { 0.0 },
        }
    }
}

/// One pass without trimming: nearest neighbours and the step's sums together. `hints` holds each source
/// point's search hint from the previous pass (see [`IcpTarget::nearest_within_hinted`]; `u32::MAX`: none) and
/// is updated.
fn fused_pass(
    source: &[Point3<f64>],
    target: &IcpTarget,
    t: &Isometry3<f64>,
    c: &Point3<f64>,
    params: &IcpParams,
    hints: &mut [u32],
) -> Sums {
    let max_d2 = params.max_correspondence_m * params.max_correspondence_m;
    let tgt = target.points();
    let normals = target.normals();
    let chunk = |(pts, hints): (&[Point3<f64>], &mut [u32])| {
        let mut acc = Sums::zero();
        for (s, hint) in pts.iter().zip(hints.iter_mut()) {
            let p = t * s;
            let hit = if params.approximate_nearest {
                target.nearest_approx_within(&p, max_d2)
            } else {
                target.nearest_within_hinted(&p, max_d2, hint)
            };
            if let Some((j, d2)) = hit {
                acc.inliers += 1;
                acc.sum_d2 += d2;
                let n = normals.map_or_else(Vector3::z, |n| n[j]);
                acc.push(params, &p, &tgt[j], &n, d2, c);
            }
        }
        acc
    };
    if source.len() >= PAR_MIN {
        // Accumulate in place per chunk (moving the ~0.5 kB sums through a fold per point costs more than the
        // arithmetic), then merge the chunks.
        source
            .par_chunks(PAR_MIN / 2)
            .zip(hints.par_chunks_mut(PAR_MIN / 2))
            .map(chunk)
            .reduce(Sums::zero, Sums::merge)
    } else {
        chunk((source, hints))
    }
}

/// One pass with trimming: correspondences first, then the sums over the kept ones.
fn trimmed_pass(
    source: &[Point3<f64>],
    target: &IcpTarget,
    t: &Isometry3<f64>,
    c: &Point3<f64>,
    params: &IcpParams,
    needed: usize,
) -> Sums {
    let max_d2 = params.max_correspondence_m * params.max_correspondence_m;
    let pairs = correspond(source, target, t, max_d2, params.approximate_nearest);
    let ev = stats(&pairs);
    let mut d2: Vec<f64> = pairs.iter().flatten().map(|&(_, d)| d).collect();
    let mut limit = f64::INFINITY;
    if !d2.is_empty() {
        let keep = (((1.0 - params.trim_fraction) * d2.len() as f64).ceil() as usize)
            .clamp(needed.min(d2.len()), d2.len());
        let (_, &mut l, _) = d2.select_nth_unstable_by(keep.max(1) - 1, |a, b| a.total_cmp(b));
        limit = l;
    }
    let tgt = target.points();
    let normals = target.normals();
    let mut acc = Sums::zero();
    for (i, pair) in pairs.iter().enumerate() {
        if let Some((j, d2)) = *pair {
            if d2 <= limit {
                let n = normals.map_or_else(Vector3::z, |n| n[j as usize]);
                acc.push(params, &(t * source[i]), &tgt[j as usize], &n, d2, c);
            }
        }
    }
    acc.inliers = ev.inliers;
    acc.sum_d2 = ev.inlier_rmse_m * ev.inlier_rmse_m * ev.inliers as f64;
    acc
}

/// Runs ICP from `init_t_target_source`, moving `source` onto `target`.
pub fn icp(
    source: &[Point3<f64>],
    target: &IcpTarget,
    init_t_target_source: &Isometry3<f64>,
    params: &IcpParams,
) -> Result<IcpResult, IcpError> {
    // On a pool thread (see `SegIcp::estimate`): the sequential step between passes then does not compete with
    // workers spinning for the next pass.
    rayon::scope(|_| icp_in_pool(source, target, init_t_target_source, params))
}

fn icp_in_pool(
    source: &[Point3<f64>],
    target: &IcpTarget,
    init_t_target_source: &Isometry3<f64>,
    params: &IcpParams,
) -> Result<IcpResult, IcpError> {
    check(source, target, params)?;
    // Large sources are visited in Morton (Z-curve) order: consecutive queries then fall in the same kd-tree
    // leaves, so the search's branches predict and its cache lines stay hot (ICP 1.4-1.7x faster on the peers'
    // randomly ordered 14k and 150k clouds). The result does not depend on the order beyond summation rounding.
    let sorted;
    let source = if source.len() >= MORTON_MIN && source.len() <= u32::MAX as usize {
        sorted = morton_sorted(source);
        &sorted[..]
    } else {
        source
    };
    let centroid_source =
        Point3::from(source.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / source.len() as f64);
    let mut t = *init_t_target_source;
    let mut prev: Option<Evaluation> = None;
    let mut at_pose: Option<Evaluation> = None;
    let mut iterations = 0;
    let mut converged = false;
    let needed = if params.method == IcpMethod::PointToPlane { 6 } else { 3 };
    // Last pass's correspondences, one buffer per call (not per iteration).
    let mut hints = vec![u32::MAX; if params.trim_fraction > 0.0 { 0 } else { source.len() }];
    while iterations < params.max_iterations {
        // Linearise about the moved source centroid, for conditioning.
        let c = t * centroid_source;
        let mut sums = if params.trim_fraction > 0.0 {
            trimmed_pass(source, target, &t, &c, params, needed)
        } else {
            fused_pass(source, target, &t, &c, params, &mut hints)
        };
        let ev = sums.evaluation(source.len());
        // Approximate passes do not give exact metrics, so they are never reported.
        at_pose = (!params.approximate_nearest).then_some(ev);
        if let Some(pe) = prev {
            if (ev.inlier_fraction - pe.inlier_fraction).abs() < params.min_fraction_change
                && (ev.inlier_rmse_m - pe.inlier_rmse_m).abs() < params.min_rmse_change_m
            {
                converged = true;
                break;
            }
        }
        prev = Some(ev);
        if sums.n < needed {
            break;
        }
        sums.mirror();
        let step = match params.method {
            IcpMethod::PointToPlane => gauss_newton_step(&sums, &c),
            IcpMethod::PointToPoint => kabsch_step(&sums, &c),
        };
        let Some((inc, rot, trans)) = step else { break };
        t = inc * t;
        at_pose = None;
        iterations += 1;
        if rot < params.min_step_rad && trans < params.min_step_m {
            converged = true;
            break;
        }
    }
    // The metrics at the returned pose: from the last pass when it was taken there, else one more pass.
    let ev = match at_pose {
        Some(ev) => ev,
        None => evaluate(source, target, &t, params.max_correspondence_m),
    };
    Ok(IcpResult {
        t_target_source: t,
        inlier_fraction: ev.inlier_fraction,
        inliers: ev.inliers,
        inlier_rmse_m: ev.inlier_rmse_m,
        iterations,
        converged,
    })
}

/// Solves H x = -g, dropping directions the data do not constrain (e.g. rotation about a symmetry axis).
/// Returns the increment (a pose in the target frame), its rotation angle and its translation at `c`.
fn gauss_newton_step(s: &Sums, c: &Point3<f64>) -> Option<(Isometry3<f64>, f64, f64)> {
    let eig = SymmetricEigen::new(s.h);
    let lmax = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
    if lmax <= 0.0 || !lmax.is_finite() {
        return None;
    }
    let mut x = Vector6::zeros();
    for k in 0..6 {
        let l = eig.eigenvalues[k];
        if l > 1e-9 * lmax {
            let u = eig.eigenvectors.column(k);
            x -= u * (u.dot(&s.g) / l);
        }
    }
    let omega = Vector3::new(x[0], x[1], x[2]);
    let v = Vector3::new(x[3], x[4], x[5]);
    let r = UnitQuaternion::from_scaled_axis(omega);
    // p' = R (p - c) + c + v
    let inc = Translation3::from(c.coords + v) * r * Translation3::from(-c.coords);
    Some((inc, omega.norm(), v.norm()))
}

/// Weighted Kabsch on sums taken about `c`.
fn kabsch_step(s: &Sums, c: &Point3<f64>) -> Option<(Isometry3<f64>, f64, f64)> {
    if s.w <= 0.0 {
        return None;
    }
    let pm = s.p / s.w;
    let qm = s.q / s.w;
    let cov = s.pq - pm * qm.transpose() * s.w;
    let svd = cov.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let v = vt.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rot = Rotation3::from_matrix_unchecked(r);
    // In coordinates about c: q = R p + tc; tc = qm - R pm. Back to absolute: q = R (p - c) + c + tc.
    let tc = qm - r * pm;
    let q = UnitQuaternion::from_rotation_matrix(&rot);
    let inc = Translation3::from(c.coords + tc) * q * Translation3::from(-c.coords);
    Some((inc, q.angle(), (inc * *c - *c).norm()))
}

/// Runs ICP stages one after another (e.g. a shrinking correspondence gate); each starts where the last ended.
/// The result's `iterations` is the total; `converged` is the last stage's.
pub fn icp_schedule(
    source: &[Point3<f64>],
    target: &IcpTarget,
    init_t_target_source: &Isometry3<f64>,
    stages: &[IcpParams],
) -> Result<IcpResult, IcpError> {
    let mut t = *init_t_target_source;
    let mut total = 0;
    let mut last = None;
    for p in stages {
        let r = icp(source, target, &t, p)?;
        t = r.t_target_source;
        total += r.iterations;
        last = Some(r);
    }
    let mut r = last.ok_or(IcpError::InvalidParameter {
        name: "stages",
        value: 0.0,
        why: "need at least one stage",
    })?;
    r.iterations = total;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::candidates::{sample_surface, PreparedMesh};
    use crate::icp::RobustKernel;
    use crate::test_shapes::part_mesh;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn setup(noise: f64) -> (Vec<Point3<f64>>, IcpTarget, Isometry3<f64>) {
        let mesh = PreparedMesh::new("part", &part_mesh()).unwrap();
        let (mp, mn) = sample_surface(&mesh, 20000, 1);
        let target = IcpTarget::new(mp, Some(mn)).unwrap();
        let (sp, _) = sample_surface(&mesh, 8000, 2);
        // Source = an independent sample moved by the inverse of the pose ICP should find.
        let t_target_source =
            Isometry3::new(Vector3::new(0.012, -0.008, 0.01), Vector3::new(0.03, -0.05, 0.06));
        let inv = t_target_source.inverse();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = Normal::new(0.0, noise.max(1e-12)).unwrap();
        let source = sp
            .iter()
            .map(|p| {
                let q = inv * p;
                Point3::new(q.x + n.sample(&mut rng), q.y + n.sample(&mut rng), q.z + n.sample(&mut rng))
            })
            .collect();
        (source, target, t_target_source)
    }

    fn err(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
        let d = a.inverse() * b;
        (d.translation.vector.norm() * 1e3, d.rotation.angle().to_degrees())
    }

    #[test]
    fn point_to_plane_recovers_a_known_pose_from_a_resampled_noisy_cloud() {
        let (src, tgt, truth) = setup(0.001);
        let r = icp(
            &src,
            &tgt,
            &Isometry3::identity(),
            &IcpParams { max_correspondence_m: 0.03, ..Default::default() },
        )
        .unwrap();
        let (mm, deg) = err(&r.t_target_source, &truth);
        assert!(mm < 1.0 && deg < 0.3, "error {mm:.3} mm {deg:.3} deg after {} iterations", r.iterations);
        assert!(r.converged);
        assert!(r.inlier_fraction > 0.99, "{}", r.inlier_fraction);
        assert!(r.inlier_rmse_m < 0.003);
    }

    #[test]
    fn point_to_point_recovers_a_known_pose() {
        let (src, tgt, truth) = setup(0.0005);
        let params = IcpParams {
            method: IcpMethod::PointToPoint,
            max_correspondence_m: 0.03,
            max_iterations: 100,
            robust: RobustKernel::None,
            ..Default::default()
        };
        let r = icp(&src, &tgt, &Isometry3::identity(), &params).unwrap();
        let (mm, deg) = err(&r.t_target_source, &truth);
        assert!(mm < 2.0 && deg < 0.5, "error {mm:.3} mm {deg:.3} deg after {} iterations", r.iterations);
    }

    #[test]
    fn trimming_and_tukey_ignore_gross_outliers() {
        let (mut src, tgt, truth) = setup(0.0005);
        // 20 % of the points replaced by junk 1-2 cm off the surface.
        for (i, p) in src.iter_mut().enumerate() {
            if i % 5 == 0 {
                p.z += 0.01 + 0.01 * ((i % 7) as f64 / 7.0);
            }
        }
        let params = IcpParams {
            max_correspondence_m: 0.03,
            trim_fraction: 0.25,
            robust: RobustKernel::Tukey { c_m: 0.006 },
            max_iterations: 50,
            ..Default::default()
        };
        let r = icp(&src, &tgt, &Isometry3::identity(), &params).unwrap();
        let (mm, deg) = err(&r.t_target_source, &truth);
        assert!(mm < 1.5 && deg < 0.4, "error {mm:.3} mm {deg:.3} deg");
    }

    #[test]
    fn bad_inputs_are_errors() {
        let (src, tgt, _) = setup(0.0);
        let p = IcpParams::default();
        assert!(matches!(icp(&[], &tgt, &Isometry3::identity(), &p), Err(IcpError::EmptySource)));
        let mut nan = src.clone();
        nan[5].y = f64::NAN;
        assert!(matches!(
            icp(&nan, &tgt, &Isometry3::identity(), &p),
            Err(IcpError::NonFinite { index: 5, .. })
        ));
        let bare = IcpTarget::new(tgt.points().to_vec(), None).unwrap();
        assert!(matches!(icp(&src, &bare, &Isometry3::identity(), &p), Err(IcpError::MissingNormals)));
        assert!(matches!(IcpTarget::new(vec![], None), Err(IcpError::EmptyTarget)));
    }
}
