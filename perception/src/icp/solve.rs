//! The ICP loop.

use super::{IcpError, IcpMethod, IcpParams, IcpResult, IcpTarget};
use nalgebra::{
    Isometry3, Matrix3, Matrix6, Point3, Rotation3, SMatrix, SVector, SymmetricEigen, Translation3, Unit,
    UnitQuaternion, Vector3, Vector6,
};
use rayon::prelude::*;

/// Below this many source points a pass runs on one thread: splitting a pass of a few thousand points saves
/// well under a millisecond, while handing it to pool threads costs their wake-up, which on a loaded machine
/// can exceed the pass itself (SegICP's fine stage, ~2.5k points, ran 2-4x slower split than whole).
const PAR_MIN: usize = 8192;

/// Source points per parallel work item of a pass: small enough that two threads share a 20k-point pass evenly
/// (5 items of 4096 split 3:2), large enough that the per-item sums and scheduling are noise. Fixed, so the
/// summation order, and with it the result, does not depend on the thread count or on work stealing.
const CHUNK: usize = 1024;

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

/// How a pass finds each source point's correspondence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Association {
    /// The nearest target point within the gate (kd-tree search).
    Exact,
    /// A near one: kd-tree descent to the query's leaf, no backtracking.
    Approximate,
    /// The nearest among the target points seen about the query's projection into the target's view.
    Projective,
}

impl Association {
    fn is_exact(self) -> bool {
        self == Association::Exact
    }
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
    association: Association,
) -> Vec<Option<(u32, f64)>> {
    let one = |s: &Point3<f64>| {
        let p = t_target_source * s;
        let hit = match association {
            Association::Exact => target.nearest_within(&p, max_d2),
            Association::Approximate => target.nearest_approx_within(&p, max_d2),
            Association::Projective => target
                .nearest_projective(&p, max_d2, false)
                .map(|(_, _, d2, at)| (target.original_index(at), d2)),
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
        // Merged in chunk order: the sum does not depend on the pool's split.
        let parts: Vec<(usize, f64)> = source.par_chunks(CHUNK).map(chunk).collect();
        parts.into_iter().fold((0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1))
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
    if params.method == IcpMethod::PointToPlane && !target.has_normals() {
        return Err(IcpError::MissingNormals);
    }
    let bad = |name, value: f64, why| Err(IcpError::InvalidParameter { name, value, why });
    if !(params.max_correspondence_m > 0.0 && params.max_correspondence_m.is_finite()) {
        return bad("max_correspondence_m", params.max_correspondence_m, "must be positive and finite");
    }
    if !(0.0..1.0).contains(&params.trim_fraction) {
        return bad("trim_fraction", params.trim_fraction, "must be in [0, 1)");
    }
    if let Some(a) = params.rotation_axis_source {
        if !(a.iter().all(|c| c.is_finite()) && a.norm() > 1e-9) {
            return bad(
                "rotation_axis_source",
                a.norm(),
                "the rotation axis must be a non-zero, finite vector",
            );
        }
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

/// The normal a step uses for target point `j`: its normal for point-to-plane, a placeholder for
/// point-to-point, which never reads it (and must not make a target with normals estimated on use estimate
/// one).
#[inline]
fn step_normal(target: &IcpTarget, params: &IcpParams, j: usize) -> Vector3<f64> {
    let normal = if params.method == IcpMethod::PointToPlane { target.normal(j) } else { None };
    normal.unwrap_or_else(Vector3::z)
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
    association: Association,
) -> Sums {
    let max_d2 = params.max_correspondence_m * params.max_correspondence_m;
    let tgt = target.points();
    let with_normal = params.method == IcpMethod::PointToPlane;
    let chunk = |(pts, hints): (&[Point3<f64>], &mut [u32])| {
        let mut acc = Sums::zero();
        for (s, hint) in pts.iter().zip(hints.iter_mut()) {
            let p = t * s;
            if association == Association::Approximate {
                if let Some((j, d2)) = target.nearest_approx_within(&p, max_d2) {
                    acc.inliers += 1;
                    acc.sum_d2 += d2;
                    acc.push(params, &p, &tgt[j], &step_normal(target, params, j), d2, c);
                }
            } else if association == Association::Projective {
                // The pair found seeds the next exact search of this point (its hint).
                if let Some((q, n, d2, at)) = target.nearest_projective(&p, max_d2, with_normal) {
                    *hint = at;
                    acc.inliers += 1;
                    acc.sum_d2 += d2;
                    acc.push(params, &p, &q, &n.unwrap_or_else(Vector3::z), d2, c);
                }
            } else if let Some((q, n, d2)) = target.nearest_point_hinted(&p, max_d2, hint, with_normal) {
                acc.inliers += 1;
                acc.sum_d2 += d2;
                acc.push(params, &p, &q, &n.unwrap_or_else(Vector3::z), d2, c);
            }
        }
        acc
    };
    if source.len() >= PAR_MIN {
        // Accumulate in place per chunk (moving the ~0.5 kB sums through a fold per point costs more than the
        // arithmetic), then merge the chunks in order: the sums do not depend on how the pool split the work.
        let parts: Vec<Sums> = source.par_chunks(CHUNK).zip(hints.par_chunks_mut(CHUNK)).map(chunk).collect();
        parts.into_iter().fold(Sums::zero(), Sums::merge)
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
    association: Association,
) -> Sums {
    let max_d2 = params.max_correspondence_m * params.max_correspondence_m;
    let pairs = correspond(source, target, t, max_d2, association);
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
    let mut acc = Sums::zero();
    for (i, pair) in pairs.iter().enumerate() {
        if let Some((j, d2)) = *pair {
            if d2 <= limit {
                let n = step_normal(target, params, j as usize);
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
    // Coarse passes (approximate correspondences) until a step moves no source point more than
    // `approximate_until_step_m`; the bound on a point's motion is the step's translation at the centroid plus
    // its angle times the source's radius about the centroid.
    let mut coarse = params.approximate_until_step_m > 0.0;
    let radius =
        if coarse { source.iter().map(|p| (p - centroid_source).norm()).fold(0.0, f64::max) } else { 0.0 };
    let mut t = *init_t_target_source;
    let mut prev: Option<Evaluation> = None;
    let mut at_pose: Option<Evaluation> = None;
    let mut iterations = 0;
    let mut converged = false;
    // Checked non-zero and finite by `check`.
    let axis_source = params.rotation_axis_source.map(Unit::new_normalize);
    let needed = match (params.method, axis_source) {
        (IcpMethod::PointToPlane, None) => 6,
        (IcpMethod::PointToPlane, Some(_)) => 4,
        (IcpMethod::PointToPoint, _) => 3,
    };
    // Last pass's correspondences, one buffer per call (not per iteration).
    let mut hints = vec![u32::MAX; if params.trim_fraction > 0.0 { 0 } else { source.len() }];
    // The coarse passes' source: every k-th point (the Morton order makes that an even spread), when capped.
    let coarse_source: Option<Vec<Point3<f64>>> =
        (coarse && params.coarse_max_points > 0 && source.len() > params.coarse_max_points).then(|| {
            let k = source.len().div_ceil(params.coarse_max_points);
            source.iter().step_by(k).copied().collect()
        });
    let mut coarse_hints = vec![u32::MAX; coarse_source.as_ref().map_or(0, |c| c.len())];
    let mut aa = (params.anderson_history > 0)
        .then(|| Anderson::new(params.anderson_history, init_t_target_source, &centroid_source));
    // With Anderson acceleration: the truncated energy (mean of min(d², gate²) over the source) of the last
    // accepted pass, and the plain ICP iterate to fall back to when an extrapolated pose raises it.
    let mut accepted_energy = f64::INFINITY;
    let mut fallback: Option<Isometry3<f64>> = None;
    // Whether the current pose is an extrapolation (not a plain ICP step).
    let mut extrapolated = false;
    let gate2 = params.max_correspondence_m * params.max_correspondence_m;
    while iterations < params.max_iterations {
        // Linearise about the moved source centroid, for conditioning.
        let c = t * centroid_source;
        let association = if coarse && params.projective_coarse && target.has_view() {
            Association::Projective
        } else if coarse || params.approximate_nearest {
            Association::Approximate
        } else {
            Association::Exact
        };
        let (pass_source, pass_hints) = match (&coarse_source, coarse) {
            (Some(cs), true) => (&cs[..], &mut coarse_hints[..]),
            _ => (source, &mut hints[..]),
        };
        let mut sums = if params.trim_fraction > 0.0 {
            trimmed_pass(pass_source, target, &t, &c, params, needed, association)
        } else {
            fused_pass(pass_source, target, &t, &c, params, pass_hints, association)
        };
        let n_pass = pass_source.len();
        let ev = sums.evaluation(n_pass);
        // Approximate passes do not give exact metrics, so they are never reported.
        at_pose = association.is_exact().then_some(ev);
        if let Some(aa) = aa.as_mut() {
            let energy = (sums.sum_d2 + (n_pass - sums.inliers) as f64 * gate2) / n_pass as f64;
            if energy > accepted_energy {
                if let Some(f) = fallback.take() {
                    // The extrapolated pose is worse than the last one: take the plain step instead.
                    aa.restart_at(&f);
                    t = f;
                    extrapolated = false;
                    at_pose = None;
                    iterations += 1;
                    continue;
                }
            }
            accepted_energy = energy;
        }
        // The stop test compares passes of the same kind only (never a coarse pass with an exact one), and none
        // while coarse.
        if let Some(pe) = prev.filter(|_| !coarse) {
            if (ev.inlier_fraction - pe.inlier_fraction).abs() < params.min_fraction_change
                && (ev.inlier_rmse_m - pe.inlier_rmse_m).abs() < params.min_rmse_change_m
            {
                match aa.as_mut() {
                    // Little progress from an extrapolated step says nothing about convergence (Anderson can
                    // stall): go on with a plain step, and stop only if that one changes as little.
                    Some(aa) if extrapolated => {
                        aa.restart_at(&t);
                        extrapolated = false;
                    }
                    _ => {
                        converged = true;
                        break;
                    }
                }
            }
        }
        prev = Some(ev);
        if sums.n < needed {
            break;
        }
        sums.mirror();
        // The restricting axis in the target frame at the current pose.
        let axis = axis_source.map(|a| t.rotation * a);
        let step = match params.method {
            IcpMethod::PointToPlane => gauss_newton_step(&sums, &c, axis.as_ref()),
            IcpMethod::PointToPoint => kabsch_step(&sums, &c, axis.as_ref()),
        };
        let Some((inc, rot, trans)) = step else { break };
        t = inc * t;
        if let Some(aa) = aa.as_mut() {
            fallback = Some(t);
            (t, extrapolated) = aa.next(&t);
        }
        at_pose = None;
        iterations += 1;
        if coarse && trans + rot * radius < params.approximate_until_step_m {
            coarse = false;
            prev = None;
            // Energies of the capped coarse source and of the whole one are not comparable.
            if coarse_source.is_some() {
                accepted_energy = f64::INFINITY;
            }
        }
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

/// Anderson acceleration (type II) of the ICP iteration seen as a fixed-point map G from one pose to the next
/// (Walker & Ni 2011; for ICP: Pavlov et al. 2018, Zhang et al. 2021). Poses are 6-vectors relative to the initial
/// pose `t0`: the rotation vector of `t * t0⁻¹` and the displacement of the source centroid `c0` (target frame,
/// metres), so rotations stay far from the log map's cut at π. The next pose is the combination of the last
/// `m + 1` iterates G(u_k) whose residuals G(u_k) - u_k combine to the least-squares smallest one.
struct Anderson {
    m: usize,
    t0: Isometry3<f64>,
    c0: Point3<f64>,
    /// The last iterates: (G(u_k), G(u_k) - u_k), oldest first.
    hist: Vec<(Vector6<f64>, Vector6<f64>)>,
    /// The current pose u_k.
    u: Vector6<f64>,
}

impl Anderson {
    fn new(m: usize, t0: &Isometry3<f64>, centroid_source: &Point3<f64>) -> Self {
        Self { m, t0: *t0, c0: t0 * centroid_source, hist: Vec::new(), u: Vector6::zeros() }
    }

    /// Forgets the history and continues from pose `t` (after a rejected extrapolation).
    fn restart_at(&mut self, t: &Isometry3<f64>) {
        self.hist.clear();
        self.u = self.param(t);
    }

    /// `t` as a 6-vector.
    fn param(&self, t: &Isometry3<f64>) -> Vector6<f64> {
        let d = t * self.t0.inverse();
        let w = d.rotation.scaled_axis();
        let v = d * self.c0 - self.c0;
        Vector6::new(w.x, w.y, w.z, v.x, v.y, v.z)
    }

    /// The pose of 6-vector `u`.
    fn pose(&self, u: &Vector6<f64>) -> Isometry3<f64> {
        let r = UnitQuaternion::from_scaled_axis(Vector3::new(u[0], u[1], u[2]));
        let v = Vector3::new(u[3], u[4], u[5]);
        Translation3::from(self.c0.coords + v) * r * Translation3::from(-self.c0.coords) * self.t0
    }

    /// The next pose from the plain ICP iterate `g` (= G(current)), and whether it is an extrapolation (else `g`
    /// itself: no history yet, or a degenerate one).
    fn next(&mut self, g: &Isometry3<f64>) -> (Isometry3<f64>, bool) {
        let gv = self.param(g);
        let f = gv - self.u;
        if self.hist.len() > self.m {
            self.hist.remove(0);
        }
        self.hist.push((gv, f));
        let k = self.hist.len();
        let mut next = gv;
        let mut extrapolated = false;
        if k >= 2 {
            let cols = k - 1;
            let mut df = nalgebra::DMatrix::<f64>::zeros(6, cols);
            let mut dg = nalgebra::DMatrix::<f64>::zeros(6, cols);
            for j in 0..cols {
                df.set_column(j, &(self.hist[j + 1].1 - self.hist[j].1));
                dg.set_column(j, &(self.hist[j + 1].0 - self.hist[j].0));
            }
            let svd = df.svd(true, true);
            if let Ok(theta) = svd.solve(&nalgebra::DVector::from_column_slice(f.as_slice()), 1e-12) {
                let step = &dg * theta;
                if step.iter().all(|x| x.is_finite()) {
                    next = gv - Vector6::from_column_slice(step.as_slice());
                    extrapolated = true;
                }
            }
        }
        self.u = next;
        if extrapolated {
            (self.pose(&next), true)
        } else {
            (*g, false)
        }
    }
}

/// Solves H x = -g, dropping directions the data do not constrain (e.g. rotation about a symmetry axis).
/// With `axis` (unit, target frame) the rotation is restricted to it: x = P y with P = [a 0; 0 I], and the
/// 4x4 system Pᵀ H P y = -Pᵀ g is solved the same way.
/// Returns the increment (a pose in the target frame), its rotation angle and its translation at `c`.
fn gauss_newton_step(
    s: &Sums,
    c: &Point3<f64>,
    axis: Option<&Unit<Vector3<f64>>>,
) -> Option<(Isometry3<f64>, f64, f64)> {
    let x = match axis {
        None => solve6(s.h, s.g)?,
        Some(a) => {
            let mut p = SMatrix::<f64, 6, 4>::zeros();
            p.fixed_view_mut::<3, 1>(0, 0).copy_from(&a.into_inner());
            p.fixed_view_mut::<3, 3>(3, 1).copy_from(&Matrix3::identity());
            let y = solve4(p.transpose() * s.h * p, p.transpose() * s.g)?;
            p * y
        }
    };
    let omega = Vector3::new(x[0], x[1], x[2]);
    let v = Vector3::new(x[3], x[4], x[5]);
    let r = UnitQuaternion::from_scaled_axis(omega);
    // p' = R (p - c) + c + v
    let inc = Translation3::from(c.coords + v) * r * Translation3::from(-c.coords);
    Some((inc, omega.norm(), v.norm()))
}

/// The solution of H x = -g in the directions H constrains (eigenvalues above 1e-9 of the largest), for the
/// fixed sizes the steps need (`SymmetricEigen` is not generic over a plain const size).
macro_rules! solve_dropping_unconstrained {
    ($name:ident, $d:literal) => {
        fn $name(h: SMatrix<f64, $d, $d>, g: SVector<f64, $d>) -> Option<SVector<f64, $d>> {
            let eig = SymmetricEigen::new(h);
            let lmax = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
            if lmax <= 0.0 || !lmax.is_finite() {
                return None;
            }
            let mut x = SVector::<f64, $d>::zeros();
            for k in 0..$d {
                let l = eig.eigenvalues[k];
                if l > 1e-9 * lmax {
                    let u = eig.eigenvectors.column(k);
                    x -= u * (u.dot(&g) / l);
                }
            }
            Some(x)
        }
    };
}
solve_dropping_unconstrained!(solve6, 6);
solve_dropping_unconstrained!(solve4, 4);

/// Weighted Kabsch on sums taken about `c`. With `axis` (unit, target frame) the rotation is the best one
/// about that axis: with the centred cross-covariance C = Σ w p qᵀ, Σ w qᵀ R(θ) p = A cos θ + B sin θ + const
/// with A = tr C − aᵀ C a and B = tr([a]ₓ C), largest at θ = atan2(B, A).
fn kabsch_step(
    s: &Sums,
    c: &Point3<f64>,
    axis: Option<&Unit<Vector3<f64>>>,
) -> Option<(Isometry3<f64>, f64, f64)> {
    if s.w <= 0.0 {
        return None;
    }
    let pm = s.p / s.w;
    let qm = s.q / s.w;
    let cov = s.pq - pm * qm.transpose() * s.w;
    let r = match axis {
        None => {
            let svd = cov.svd(true, true);
            let (u, vt) = (svd.u?, svd.v_t?);
            let v = vt.transpose();
            let d = (v * u.transpose()).determinant().signum();
            v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose()
        }
        Some(a) => {
            let av = a.into_inner();
            let a_trace = cov.trace() - av.dot(&(cov * av));
            let b = (av.cross_matrix() * cov).trace();
            Rotation3::from_axis_angle(a, b.atan2(a_trace)).into_inner()
        }
    };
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

    /// The part rendered from 1 m (the target, with its render camera as the view) and a noisy render of it from
    /// 8° and 3 cm away (the source), moved by the inverse of the pose ICP should find.
    fn rendered_setup() -> (Vec<Point3<f64>>, IcpTarget, Isometry3<f64>) {
        use crate::candidates::{render_visible, ViewCamera};
        use crate::test_shapes::look_at;
        let mesh = PreparedMesh::new("part", &part_mesh()).unwrap();
        let cam = ViewCamera { width: 200, height: 200, focal_px: 500.0 };
        let t_object_view = look_at(Point3::new(0.6, -0.5, 0.6), Point3::origin());
        let tgt = render_visible(&mesh, &t_object_view, &cam);
        let target = IcpTarget::new(tgt.points, Some(tgt.normals))
            .unwrap()
            .with_view(&cam.projective(&t_object_view))
            .unwrap();
        let src = render_visible(&mesh, &look_at(Point3::new(0.62, -0.42, 0.64), Point3::origin()), &cam);
        let t_target_source =
            Isometry3::new(Vector3::new(0.02, -0.01, 0.01), Vector3::new(0.04, -0.05, 0.06));
        let inv = t_target_source.inverse();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let n = Normal::new(0.0, 0.0008).unwrap();
        let source =
            src.points.iter().map(|p| inv * p + Vector3::from_fn(|_, _| n.sample(&mut rng))).collect();
        (source, target, t_target_source)
    }

    #[test]
    fn a_projective_coarse_start_ends_at_the_exact_runs_pose() {
        let (src, tgt, truth) = rendered_setup();
        assert!(tgt.has_view() && src.len() > 5000, "{} source points", src.len());
        let exact = unweighted(IcpMethod::PointToPlane);
        let a = icp(&src, &tgt, &Isometry3::identity(), &exact).unwrap();
        for cap in [0, 1000] {
            let p = IcpParams {
                approximate_until_step_m: 0.001,
                projective_coarse: true,
                coarse_max_points: cap,
                ..exact
            };
            let b = icp(&src, &tgt, &Isometry3::identity(), &p).unwrap();
            assert!(b.converged);
            let (mm, deg) = err(&a.t_target_source, &b.t_target_source);
            assert!(mm < 0.02 && deg < 0.01, "cap {cap}: {mm:.4} mm {deg:.4} deg from the exact run");
            let (mm, deg) = err(&b.t_target_source, &truth);
            assert!(mm < 1.0 && deg < 0.2, "cap {cap}: error {mm:.3} mm {deg:.3} deg");
            // Exact metrics at the returned pose.
            let ev = evaluate(&src, &tgt, &b.t_target_source, exact.max_correspondence_m);
            assert_eq!(ev.inliers, b.inliers);
        }
        // Without a view the same parameters fall back to the kd-tree descent: the approximate coarse start's
        // answer, bit for bit.
        let (sp, tn) = (tgt.points().to_vec(), tgt.normals().map(|n| n.to_vec()));
        let plain = IcpTarget::new(sp, tn).unwrap();
        let p = IcpParams { approximate_until_step_m: 0.001, projective_coarse: true, ..exact };
        let q = IcpParams { projective_coarse: false, ..p };
        assert_eq!(
            icp(&src, &plain, &Isometry3::identity(), &p).unwrap(),
            icp(&src, &plain, &Isometry3::identity(), &q).unwrap()
        );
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

    /// Plain ICP of `method` for the synthetic pose tests: 3 cm gate, up to 100 iterations, no robust kernel.
    fn unweighted(method: IcpMethod) -> IcpParams {
        IcpParams {
            method,
            max_correspondence_m: 0.03,
            max_iterations: 100,
            robust: RobustKernel::None,
            ..Default::default()
        }
    }

    #[test]
    fn a_rotation_axis_restricts_both_methods_to_yaw_and_translation() {
        // A truth that is a pure rotation about the source's tilted "up" plus a translation: restricted ICP
        // recovers it; the start's tilt about another axis stays exactly as it was.
        let (src, tgt, t0) = setup(0.0);
        let up_source = Vector3::new(0.2, -0.3, 1.0).normalize();
        let truth = Translation3::new(0.012, -0.008, 0.005)
            * UnitQuaternion::from_axis_angle(&Unit::new_normalize(up_source), 0.15);
        let src_moved: Vec<Point3<f64>> = src.iter().map(|p| truth.inverse() * (t0 * p)).collect();
        for method in [IcpMethod::PointToPlane, IcpMethod::PointToPoint] {
            let params = unweighted(method).with_rotation_axis(Some(up_source * 3.0));
            let r = icp(&src_moved, &tgt, &Isometry3::identity(), &params).unwrap();
            let (mm, deg) = err(&r.t_target_source, &truth);
            // Point-to-point creeps to its minimum (as unrestricted: see the next test), so its bound is wider.
            let max_deg = if method == IcpMethod::PointToPlane { 0.1 } else { 0.3 };
            assert!(mm < 0.5 && deg < max_deg, "{method:?}: error {mm:.3} mm {deg:.3} deg");
            let axis_after = r.t_target_source.rotation * up_source;
            assert!((axis_after - up_source).norm() < 1e-9, "{method:?}: the axis moved: {axis_after:?}");
            // Started tilted 5° about a perpendicular axis, the result keeps that tilt exactly.
            let tilt =
                UnitQuaternion::from_axis_angle(&Unit::new_normalize(up_source.cross(&Vector3::x())), 0.087);
            let start = Isometry3::from_parts(Translation3::identity(), tilt);
            let r = icp(&src_moved, &tgt, &start, &params).unwrap();
            let a = (r.t_target_source.rotation * up_source).angle(&up_source);
            assert!((a - 0.087).abs() < 1e-9, "{method:?}: tilt {a}");
        }
        let zero = unweighted(IcpMethod::PointToPlane).with_rotation_axis(Some(Vector3::zeros()));
        assert!(matches!(
            icp(&src, &tgt, &Isometry3::identity(), &zero),
            Err(IcpError::InvalidParameter { name: "rotation_axis_source", .. })
        ));
    }

    #[test]
    fn point_to_point_recovers_a_known_pose() {
        let (src, tgt, truth) = setup(0.0005);
        let params = unweighted(IcpMethod::PointToPoint);
        let r = icp(&src, &tgt, &Isometry3::identity(), &params).unwrap();
        let (mm, deg) = err(&r.t_target_source, &truth);
        assert!(mm < 2.0 && deg < 0.5, "error {mm:.3} mm {deg:.3} deg after {} iterations", r.iterations);
    }

    #[test]
    fn a_coarse_start_ends_at_the_exact_runs_pose() {
        let (src, tgt, truth) = setup(0.001);
        for method in [IcpMethod::PointToPlane, IcpMethod::PointToPoint] {
            let exact = unweighted(method);
            let coarse = IcpParams { approximate_until_step_m: 0.002, ..exact };
            let a = icp(&src, &tgt, &Isometry3::identity(), &exact).unwrap();
            let b = icp(&src, &tgt, &Isometry3::identity(), &coarse).unwrap();
            assert!(b.converged);
            let (mm, deg) = err(&a.t_target_source, &b.t_target_source);
            // Point-to-point creeps to its minimum, so where the stop test fires moves by hundredths of a degree.
            let (max_mm, max_deg) =
                if method == IcpMethod::PointToPlane { (0.01, 0.005) } else { (0.1, 0.05) };
            assert!(mm < max_mm && deg < max_deg, "{method:?}: {mm:.4} mm {deg:.4} deg apart");
            let (mm, deg) = err(&b.t_target_source, &truth);
            assert!(mm < 2.0 && deg < 0.5, "{method:?}: error {mm:.3} mm {deg:.3} deg");
            // The metrics are exact ones, at the returned pose (up to summation order: ICP visits the points in
            // Morton order).
            let ev = evaluate(&src, &tgt, &b.t_target_source, 0.03);
            assert_eq!(ev.inliers, b.inliers);
            assert!((ev.inlier_rmse_m - b.inlier_rmse_m).abs() < 1e-12 * b.inlier_rmse_m);
        }
    }

    #[test]
    fn anderson_acceleration_converges_point_to_point_in_fewer_iterations() {
        let (src, tgt, truth) = setup(0.0005);
        let plain = unweighted(IcpMethod::PointToPoint);
        let a = icp(&src, &tgt, &Isometry3::identity(), &plain).unwrap();
        let b = icp(&src, &tgt, &Isometry3::identity(), &IcpParams { anderson_history: 3, ..plain }).unwrap();
        assert!(b.converged);
        assert!(b.iterations < a.iterations, "{} vs {} iterations", b.iterations, a.iterations);
        let (mm_a, deg_a) = err(&a.t_target_source, &truth);
        let (mm_b, deg_b) = err(&b.t_target_source, &truth);
        assert!(mm_b < 2.0 && deg_b < 0.5, "error {mm_b:.3} mm {deg_b:.3} deg");
        // At least as close to the minimum: no higher RMSE than the plain run's at its stop.
        assert!(
            b.inlier_rmse_m <= a.inlier_rmse_m * (1.0 + 1e-9),
            "{} vs {}",
            b.inlier_rmse_m,
            a.inlier_rmse_m
        );
        // And here nearer the truth too.
        assert!(mm_b <= mm_a && deg_b <= deg_a, "{mm_b} mm {deg_b} deg vs {mm_a} mm {deg_a} deg");
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let mesh = PreparedMesh::new("part", &part_mesh()).unwrap();
        let (mp, mn) = sample_surface(&mesh, 10000, 1);
        let target = IcpTarget::new(mp, Some(mn)).unwrap();
        // Above PAR_MIN, so the passes run split.
        let (sp, _) = sample_surface(&mesh, 3 * PAR_MIN, 2);
        let t = Isometry3::new(Vector3::new(0.01, -0.006, 0.004), Vector3::new(0.03, -0.04, 0.05));
        let source: Vec<Point3<f64>> = sp.iter().map(|p| t * p).collect();
        for method in [IcpMethod::PointToPlane, IcpMethod::PointToPoint] {
            let p = IcpParams { method, max_correspondence_m: 0.03, ..Default::default() };
            let run = |threads| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| icp(&source, &target, &Isometry3::identity(), &p).unwrap())
            };
            let one = run(1);
            for threads in [2, 3] {
                assert_eq!(run(threads), one, "{method:?} on {threads} threads");
            }
        }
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
