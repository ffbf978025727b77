//! Frame-to-model tracking: projective data association against the predicted view, point-to-plane ICP and
//! an image term (labels or grey), solved jointly as one 6x6 Gauss-Newton system per iteration,
//! coarse to fine over the 3-level pyramid.
//!
//! The unknown is `T_pred_cur`, the live camera in the predicted view's camera frame. A point `v` of the live
//! frame maps to `p = T v`; it projects into the predicted view at `π(p)`. With the left update
//! `p ← p + ω × p + τ`:
//! - ICP residual `r = n_m · (p − q_m)`, Jacobian `[p × n_m, n_m]`, kept when `|p − q_m| < 0.10 m` and the
//!   normals are within 20 degrees (ElasticFusion);
//! - image residual `r = S_model(π(p)) − S_live(u)`, Jacobian `[p × g, g]` with `g = ∇S_model · ∂π/∂p`
//!   (the label term `E_label = Σ (S(u, C_t) − S(ζ(ξ), Ĉ_{t−1}))²` of SegICP-DSR, or ElasticFusion's
//!   photometric term on grey), Huber-weighted, kept only where the ICP association holds;
//! - `A = A_image + w²·A_icp`, `b = b_image + w²·b_icp`, `δ = −A⁻¹ b`.

use nalgebra::{Isometry3, Matrix6, Translation3, UnitQuaternion, Vector3, Vector6};
use rayon::prelude::*;
use serde::Serialize;

use super::camera::{FusionCamera, LANES};
use super::math::{cross, dot, is_valid_normal, sub, to_lanes, Rigid32};
use super::params::{FusionParams, TrackingMode, PYRAMID_LEVELS};
use super::pyramid::{LevelMaps, MapPyramid};
use super::simd::avx2_multiversion;

/// Normal equations of one term: the upper triangle of JᵀWJ (21), JᵀWr (6), the residual sum of squares and
/// the count.
#[derive(Clone, Copy, Debug, Default)]
struct Normal {
    a: [f64; 21],
    b: [f64; 6],
    sse: f64,
    n: usize,
}

/// [`Normal`] in f32 for one image row (at most a few hundred terms of order one: f32 keeps ~6 digits, far
/// below the noise), widened to f64 when rows are summed.
#[derive(Clone, Copy, Debug)]
struct RowNormal {
    a: [f32; 21],
    b: [f32; 6],
    sse: f32,
    n: u32,
}

impl Default for RowNormal {
    fn default() -> Self {
        Self { a: [0.0; 21], b: [0.0; 6], sse: 0.0, n: 0 }
    }
}

/// Terms a [`BlockedNormal`] collects before it adds them to its sums.
const BLOCK: usize = 64;
/// Independent partial sums per normal-equation entry: the adds of consecutive terms go to different lanes,
/// so the compiler turns them into vector instructions (it may not reorder a single float sum itself).
const SUM_LANES: usize = 8;

/// The normal equations of one term over a chunk of points, accumulated in blocks: each term's Jacobian,
/// residual and weight are stored component by component (one array per component), and a full block is
/// added to the sums entry by entry over [`SUM_LANES`] lanes, instead of a scalar rank-one update per term.
/// The sums (lanes in order, then blocks in order) depend only on the terms, not on the threads.
#[derive(Clone, Debug)]
struct BlockedNormal {
    j: [[f32; BLOCK]; 6],
    r: [f32; BLOCK],
    w: [f32; BLOCK],
    len: usize,
    a: [[f32; SUM_LANES]; 21],
    b: [[f32; SUM_LANES]; 6],
    sse: [f32; SUM_LANES],
    n: u32,
}

impl Default for BlockedNormal {
    fn default() -> Self {
        Self {
            j: [[0.0; BLOCK]; 6],
            r: [0.0; BLOCK],
            w: [0.0; BLOCK],
            len: 0,
            a: [[0.0; SUM_LANES]; 21],
            b: [[0.0; SUM_LANES]; 6],
            sse: [0.0; SUM_LANES],
            n: 0,
        }
    }
}

/// `acc[l] += x[l]·y[l]` over the lanes of consecutive [`SUM_LANES`]-wide groups of `x` and `y`.
#[inline(always)]
fn lane_dot(acc: &mut [f32; SUM_LANES], x: &[f32], y: &[f32]) {
    for (xs, ys) in x.chunks_exact(SUM_LANES).zip(y.chunks_exact(SUM_LANES)) {
        for l in 0..SUM_LANES {
            acc[l] += xs[l] * ys[l];
        }
    }
}

impl BlockedNormal {
    /// Adds the term `w·(j·δ + r)²`.
    #[inline(always)]
    fn add(&mut self, j: [f32; 6], r: f32, w: f32) {
        let k = self.len;
        for (c, x) in self.j.iter_mut().zip(j) {
            c[k] = x;
        }
        self.r[k] = r;
        self.w[k] = w;
        self.len += 1;
        if self.len == BLOCK {
            self.flush();
        }
    }

    /// Adds the stored terms to the sums (the tail up to a whole lane group padded with zero terms).
    #[inline(always)]
    fn flush(&mut self) {
        let n = self.len.div_ceil(SUM_LANES) * SUM_LANES;
        for c in self.j.iter_mut() {
            c[self.len..n].fill(0.0);
        }
        self.r[self.len..n].fill(0.0);
        self.w[self.len..n].fill(0.0);
        // wj[a] = w·j[a], as the scalar update's `w · j[a]`.
        let mut wj = [[0.0f32; BLOCK]; 6];
        for (o, c) in wj.iter_mut().zip(&self.j) {
            for ((x, &jc), &w) in o[..n].iter_mut().zip(&c[..n]).zip(&self.w[..n]) {
                *x = w * jc;
            }
        }
        let mut k = 0;
        for (a, wa) in wj.iter().enumerate() {
            for jb in &self.j[a..] {
                lane_dot(&mut self.a[k], &wa[..n], &jb[..n]);
                k += 1;
            }
            lane_dot(&mut self.b[a], &wa[..n], &self.r[..n]);
        }
        let mut wr = [0.0f32; BLOCK];
        for ((x, &w), &r) in wr[..n].iter_mut().zip(&self.w[..n]).zip(&self.r[..n]) {
            *x = w * r;
        }
        lane_dot(&mut self.sse, &wr[..n], &self.r[..n]);
        self.n += self.len as u32;
        self.len = 0;
    }

    /// The sums, lanes added in order.
    #[inline(always)]
    fn finish(mut self) -> RowNormal {
        if self.len > 0 {
            self.flush();
        }
        let sum = |x: &[f32; SUM_LANES]| x.iter().fold(0.0f32, |s, &v| s + v);
        let mut out = RowNormal { n: self.n, sse: sum(&self.sse), ..RowNormal::default() };
        for (o, x) in out.a.iter_mut().zip(&self.a) {
            *o = sum(x);
        }
        for (o, x) in out.b.iter_mut().zip(&self.b) {
            *o = sum(x);
        }
        out
    }
}

impl Normal {
    fn merge_row(mut self, o: &RowNormal) -> Normal {
        for k in 0..21 {
            self.a[k] += o.a[k] as f64;
        }
        for k in 0..6 {
            self.b[k] += o.b[k] as f64;
        }
        self.sse += o.sse as f64;
        self.n += o.n as usize;
        self
    }

    fn matrices(&self) -> (Matrix6<f64>, Vector6<f64>) {
        let mut m = Matrix6::zeros();
        let mut k = 0;
        for a in 0..6 {
            for b in a..6 {
                m[(a, b)] = self.a[k];
                m[(b, a)] = self.a[k];
                k += 1;
            }
        }
        (m, Vector6::from_column_slice(&self.b))
    }
}

/// Nearest integer pixel of a level coordinate, or `None` outside `0..w` x `0..h` (a cast instead of
/// `f32::round`, which is a libm call on the baseline x86-64 target).
#[inline(always)]
pub(crate) fn nearest_pixel(px: [f32; 2], w: usize, h: usize) -> Option<usize> {
    if !(px[0] >= -0.5 && px[1] >= -0.5) {
        return None;
    }
    let (u, v) = ((px[0] + 0.5) as usize, (px[1] + 0.5) as usize);
    (u < w && v < h).then_some(v * w + u)
}

/// What tracking found for one frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrackingStats {
    /// Gauss-Newton iterations run, all levels.
    pub iterations: usize,
    /// ICP correspondences at the finest level's last iteration.
    pub icp_correspondences: usize,
    /// Image-term correspondences at the finest level's last iteration.
    pub image_correspondences: usize,
    /// RMS point-to-plane residual at the last iteration, metres.
    pub icp_rmse_m: f64,
    /// False when the finest level had too few correspondences (the pose is then the initial guess moved
    /// only by the levels that worked).
    pub converged: bool,
}

#[inline(always)]
fn bilinear(level: &LevelMaps, x: f32, y: f32) -> Option<(f32, [f32; 2])> {
    if x < 0.0 || y < 0.0 {
        return None;
    }
    let (x0, y0) = (x as usize, y as usize);
    if x0 + 1 >= level.width || y0 + 1 >= level.height {
        return None;
    }
    let i = y0 * level.width + x0;
    if level.informative_block[i] == 0 {
        // An invalid neighbour (None below) or four zero gradients (a zero g, skipped by the caller).
        return None;
    }
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let idx = [i, i + 1, i + level.width, i + level.width + 1];
    let wts = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
    let (mut s, mut g) = (0.0f32, [0.0f32; 2]);
    for k in 0..4 {
        let a = level.intensity[idx[k]];
        let gr = level.gradient[idx[k]];
        if !(a.is_finite() && gr[0].is_finite()) {
            return None;
        }
        s += wts[k] * a;
        g[0] += wts[k] * gr[0];
        g[1] += wts[k] * gr[1];
    }
    Some((s, g))
}

/// A live point of one level, camera frame: vertex (metres), unit normal, image intensity (NaN: none).
#[derive(Clone, Copy, Debug, Default)]
struct LivePoint {
    v: [f32; 3],
    n: [f32; 3],
    a: f32,
}

/// Live points per accumulation chunk: fixed, so the sums (chunk by chunk, in order) do not depend on the
/// number of threads; small enough that the f32 chunk sums keep ~6 digits.
const POINTS_PER_CHUNK: usize = 1024;

/// Buffers of [`track_with`], reused from frame to frame.
#[derive(Debug, Default)]
pub struct TrackScratch {
    points: Vec<LivePoint>,
    sums: Vec<(RowNormal, RowNormal)>,
}

/// The valid live points of a level (vertex and normal both valid), every `stride`-th pixel of every
/// `stride`-th row with the columns staggered from row to row so the sample is not a fixed sub-grid; gathered
/// once per level so the Gauss-Newton iterations run over a dense list.
fn gather_points(live: &LevelMaps, stride: usize, out: &mut Vec<LivePoint>) {
    out.clear();
    let w = live.width;
    for v in (0..live.height).step_by(stride) {
        for u in ((v / stride) % stride..w).step_by(stride) {
            let i = v * w + u;
            let (vl, nl) = (live.vertex[i], live.normal[i]);
            if vl[2] > 0.0 && is_valid_normal(nl) {
                out.push(LivePoint { v: vl, n: nl, a: live.intensity[i] });
            }
        }
    }
}

/// What [`accumulate_chunk`] needs besides the points and the model.
#[derive(Clone, Copy, Debug)]
struct AccumConsts {
    level: usize,
    max_d2: f32,
    cos_max: f32,
    lfx: f32,
    lfy: f32,
    huber: f32,
    icp_huber: f32,
    use_image: bool,
}

avx2_multiversion! {
    /// The ICP and image terms of one chunk of live points against the model level.
    fn accumulate_chunk(
        camera: &FusionCamera,
        chunk: &[LivePoint],
        model: &LevelMaps,
        t: &Rigid32,
        k: &AccumConsts,
    ) -> (RowNormal, RowNormal) {
        let AccumConsts { level, max_d2, cos_max, lfx, lfy, huber, icp_huber, use_image } = *k;
        let (mut icp, mut img) = (BlockedNormal::default(), BlockedNormal::default());
        for group in chunk.chunks(LANES) {
            // Transform and projection of the group lane by lane (vector code); the association, with
            // its scattered reads, per point.
            let p = to_lanes(group.iter().map(|lp| lp.v));
            let (p, pu, pv, projected) = camera.move_and_project_lanes(t, &p);
            for (l, lp) in group.iter().enumerate() {
                if !projected[l] {
                    continue;
                }
                let p = [p[0][l], p[1][l], p[2][l]];
                let px = FusionCamera::to_level([pu[l], pv[l]], level);
                let Some(j) = nearest_pixel(px, model.width, model.height) else { continue };
                let q = model.vertex[j];
                let nq = model.normal[j];
                if q[2] <= 0.0 || !is_valid_normal(nq) {
                    continue;
                }
                let d = sub(p, q);
                if dot(d, d) > max_d2 || dot(t.rotate(lp.n), nq) < cos_max {
                    continue;
                }
                let r = dot(nq, d);
                let c = cross(p, nq);
                let wr = if r.abs() <= icp_huber { 1.0 } else { icp_huber / r.abs() };
                icp.add([c[0], c[1], c[2], nq[0], nq[1], nq[2]], r, wr);
                if !use_image || !lp.a.is_finite() {
                    continue;
                }
                let Some((a_model, g)) = bilinear(model, px[0], px[1]) else { continue };
                if g[0] == 0.0 && g[1] == 0.0 {
                    // Flat intensity: no information about motion, only noise in the residual.
                    continue;
                }
                let iz = 1.0 / p[2];
                let gw = [
                    g[0] * lfx * iz,
                    g[1] * lfy * iz,
                    -(g[0] * lfx * p[0] + g[1] * lfy * p[1]) * iz * iz,
                ];
                let ri = a_model - lp.a;
                let wt = if ri.abs() <= huber { 1.0 } else { huber / ri.abs() };
                let c = cross(p, gw);
                img.add([c[0], c[1], c[2], gw[0], gw[1], gw[2]], ri, wt);
            }
        }
        (icp.finish(), img.finish())
    }
}

#[allow(clippy::too_many_arguments)]
fn accumulate(
    camera: &FusionCamera,
    points: &[LivePoint],
    model: &LevelMaps,
    level: usize,
    t: &Rigid32,
    params: &FusionParams,
    use_image: bool,
    sums: &mut Vec<(RowNormal, RowNormal)>,
) -> (Normal, Normal) {
    let max_d2 = params.icp_max_distance_m * params.icp_max_distance_m;
    let cos_max = params.icp_max_angle_rad.cos();
    let (lfx, lfy) = (camera.levels[level].fx, camera.levels[level].fy);
    // The label term's threshold is in label ids; its residuals are in ids x scale.
    let huber = match params.mode {
        TrackingMode::IcpLabel => params.image_huber * params.label_intensity_scale,
        _ => params.image_huber,
    };
    // Robust weights only at full resolution: at the coarse levels the misalignment itself is larger than
    // the threshold and Huber weights would slow convergence down.
    let icp_huber = if level == 0 { params.icp_huber_m } else { f32::INFINITY };
    let k = AccumConsts { level, max_d2, cos_max, lfx, lfy, huber, icp_huber, use_image };
    points
        .par_chunks(POINTS_PER_CHUNK)
        .map(|chunk| accumulate_chunk(camera, chunk, model, t, &k))
        .collect_into_vec(sums);
    // Summed in chunk order, so the result does not depend on how rayon split the work.
    sums.iter()
        .fold((Normal::default(), Normal::default()), |a, b| (a.0.merge_row(&b.0), a.1.merge_row(&b.1)))
}

/// Tracks the live pyramid against the model's predicted view, from `init` (`T_pred_cur`).
pub fn track(
    camera: &FusionCamera,
    live: &MapPyramid,
    model: &MapPyramid,
    params: &FusionParams,
    init: Isometry3<f64>,
) -> (Isometry3<f64>, TrackingStats) {
    track_with(&mut TrackScratch::default(), camera, live, model, params, init)
}

/// [`track`] with buffers kept by the caller between frames.
pub fn track_with(
    scratch: &mut TrackScratch,
    camera: &FusionCamera,
    live: &MapPyramid,
    model: &MapPyramid,
    params: &FusionParams,
    init: Isometry3<f64>,
) -> (Isometry3<f64>, TrackingStats) {
    let use_image = matches!(params.mode, TrackingMode::IcpRgb | TrackingMode::IcpLabel);
    let w2 = (params.icp_weight as f64).powi(2);
    let mut t = init;
    let TrackScratch { points, sums } = scratch;
    let mut stats = TrackingStats {
        iterations: 0,
        icp_correspondences: 0,
        image_correspondences: 0,
        icp_rmse_m: 0.0,
        converged: false,
    };
    for level in (0..PYRAMID_LEVELS).rev() {
        let min_corr = (params.min_correspondences >> (2 * level)).max(12);
        // The finest level may take every `stride`-th pixel of every `stride`-th row (against the
        // full-resolution model): the coarse levels have done the large motion, and a quarter of 640x480
        // still gives ~10^5 correspondences, while a full level 0 would cost more than the whole frame budget
        // on two cores.
        let stride = if level == 0 { params.level0_stride.max(1) } else { 1 };
        if params.iterations[level] > 0 {
            gather_points(&live.levels[level], stride, points);
        }
        let eps = if level == 0 { params.convergence_eps } else { params.coarse_convergence_eps };
        for _ in 0..params.iterations[level] {
            let (icp, img) = accumulate(
                camera,
                points,
                &model.levels[level],
                level,
                &Rigid32::from_isometry(&t),
                params,
                use_image,
                sums,
            );
            stats.iterations += 1;
            if level == 0 {
                stats.icp_correspondences = icp.n;
                stats.image_correspondences = img.n;
                stats.icp_rmse_m = if icp.n > 0 { (icp.sse / icp.n as f64).sqrt() } else { 0.0 };
            }
            if icp.n < min_corr {
                break;
            }
            let (ai, bi) = icp.matrices();
            let (mut a, mut b) = (ai * w2, bi * w2);
            if use_image && img.n > 0 {
                let (ag, bg) = img.matrices();
                a += ag;
                b += bg;
            }
            // A tiny Levenberg term keeps directions the data does not constrain from drifting.
            let damp = 1e-9 * a.trace().max(1e-12);
            for k in 0..6 {
                a[(k, k)] += damp;
            }
            let Some(chol) = a.cholesky() else { break };
            let delta = -chol.solve(&b);
            let rot = UnitQuaternion::from_scaled_axis(Vector3::new(delta[0], delta[1], delta[2]));
            let step = Isometry3::from_parts(Translation3::new(delta[3], delta[4], delta[5]), rot);
            t = step * t;
            // Keep the quaternion unit: poses are chained frame after frame and the error of an unnormalised
            // quaternion compounds through inverse-and-compose (the norm error triples per frame).
            t.rotation.renormalize();
            if level == 0 {
                stats.converged = true;
            }
            if delta.norm() < eps {
                break;
            }
        }
    }
    (t, stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The blocked sums agree with a plain f64 rank-one accumulation, for term counts around the block and
    /// lane sizes.
    #[test]
    fn blocked_normal_equations_match_a_rank_one_accumulation() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for count in [0usize, 1, 7, 8, 9, 63, 64, 65, 200, 1024] {
            let mut blocked = BlockedNormal::default();
            let (mut a, mut b, mut sse) = ([0.0f64; 21], [0.0f64; 6], 0.0f64);
            for _ in 0..count {
                let j: [f32; 6] = std::array::from_fn(|_| rng.random_range(-1.0f32..1.0));
                let (r, w) = (rng.random_range(-0.1f32..0.1), rng.random_range(0.1f32..1.0));
                blocked.add(j, r, w);
                let mut k = 0;
                for p in 0..6 {
                    for q in p..6 {
                        a[k] += (w * j[p]) as f64 * j[q] as f64;
                        k += 1;
                    }
                    b[p] += (w * j[p]) as f64 * r as f64;
                }
                sse += (w * r) as f64 * r as f64;
            }
            let got = blocked.finish();
            assert_eq!(got.n as usize, count);
            let close = |x: f32, y: f64| (x as f64 - y).abs() <= 1e-5 * (1.0 + y.abs());
            assert!(got.a.iter().zip(&a).all(|(&x, &y)| close(x, y)), "{count}: {:?} vs {a:?}", got.a);
            assert!(got.b.iter().zip(&b).all(|(&x, &y)| close(x, y)), "{count}");
            assert!(close(got.sse, sse), "{count}");
        }
    }
}
