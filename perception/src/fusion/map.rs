//! The surfel map: fusion of a tracked frame by confidence-weighted averaging, new surfels where nothing
//! matches, and removal of surfels that stay unstable.

use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::Isometry3;
use rayon::prelude::*;

use super::camera::{FusionCamera, LANES};
use super::math::{dot, is_valid_normal, sub, Rigid32};
use super::params::FusionParams;
use super::predict::NO_SURFEL;
use super::surfel::{Surfel, MAX_LABELS, NO_LABEL};

/// Smallest |n_z| of a measurement that is fused (about 78 degrees from the viewing axis): grazing pixels
/// have large, unreliable footprints.
const MIN_ABS_NZ: f32 = 0.2;

/// A frame's measurements in the depth camera, level 0, row-major.
#[derive(Clone, Copy, Debug)]
pub struct Measurements<'a> {
    /// Raw (unfiltered) depth, metres, 0 invalid: positions are averaged from raw depth, as the filtered one
    /// smears edges.
    pub depth_m: &'a [f32],
    /// Normals from the filtered depth, camera frame (zero: invalid).
    pub normal: &'a [[f32; 3]],
    /// Label per pixel ([`NO_LABEL`]: unknown).
    pub labels: &'a [u8],
    /// Colour per pixel (used when `has_color`).
    pub colors: &'a [[u8; 3]],
    /// Whether `colors` holds colour.
    pub has_color: bool,
}

/// The predicted view as fusion associates with it: per level-0 pixel, the index of the surfel seen there
/// ([`NO_SURFEL`]: none) and that surfel's position and unit normal in the predicted camera's frame
/// (metres) and its radius (metres).
#[derive(Clone, Copy, Debug)]
pub struct PredictedSurfels<'a> {
    /// Surfel index per pixel.
    pub index: &'a [u32],
    /// Surfel position per pixel, predicted camera frame, metres.
    pub vertex: &'a [[f32; 3]],
    /// Surfel normal per pixel, predicted camera frame.
    pub normal: &'a [[f32; 3]],
    /// Surfel radius per pixel, metres.
    pub radius: &'a [f32],
}

/// Counts of one fusion step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FuseStats {
    /// Measurements that matched an existing surfel (including ones that lost it to a closer pixel).
    pub matched: usize,
    /// Surfels updated (at most one measurement each per frame).
    pub updated: usize,
    /// Surfels created.
    pub created: usize,
    /// Surfels removed as unstable.
    pub removed: usize,
}

/// The map: every surfel, plus per-surfel and per-pixel scratch reused between frames.
#[derive(Debug, Default)]
pub struct SurfelMap {
    surfels: Vec<Surfel>,
    /// Per surfel: the best claiming pixel of this frame (key << 32 | pixel), `u64::MAX` when none; left all
    /// `u64::MAX` between frames.
    claims: Vec<AtomicU64>,
    /// Per pixel: this frame's measurement in the world frame.
    meas: Vec<Measurement>,
    /// Per pixel: ElasticFusion's radial weight exp(-γ²/2σ²) and the σ it was made for.
    weights: Vec<f32>,
    weights_sigma: f32,
    /// Time the last [`SurfelMap::fuse`] spent updating and creating surfels, milliseconds.
    last_update_ms: f64,
    /// A count of leading surfels all at or above a confidence threshold, and that threshold (see
    /// [`SurfelMap::remove_unstable`]).
    stable_prefix: (usize, f32),
}

/// Surfels per parallel run of the update.
const UPDATE_RUN: usize = 4096;
/// How many surfels ahead the update prefetches the claimed measurement.
const PREFETCH_AHEAD: usize = 16;

/// Asks the CPU to bring the cache lines of `x` in (a hint with no effect on results).
#[inline(always)]
fn prefetch(x: &Measurement) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = (x as *const Measurement).cast::<i8>();
        // SAFETY: a prefetch is a hint that never faults; both addresses lie inside `*x`.
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>(p);
            _mm_prefetch::<_MM_HINT_T0>(p.add(std::mem::size_of::<Measurement>() - 1));
        }
    }
}

/// What one pixel becomes.
const STATUS_SKIP: u8 = 0;
const STATUS_MATCHED: u8 = 1;
const STATUS_NEW: u8 = 2;

#[derive(Clone, Copy, Debug, Default)]
struct Measurement {
    p: [f32; 3],
    n: [f32; 3],
    radius: f32,
    weight: f32,
}

impl SurfelMap {
    /// An empty map.
    pub fn new() -> Self {
        Self::default()
    }

    /// All surfels.
    pub fn surfels(&self) -> &[Surfel] {
        &self.surfels
    }

    /// Number of surfels.
    pub fn len(&self) -> usize {
        self.surfels.len()
    }

    /// True when the map is empty.
    pub fn is_empty(&self) -> bool {
        self.surfels.is_empty()
    }

    /// Time the last [`SurfelMap::fuse`] spent on the update of matched surfels and on new surfels (the
    /// rest of it is association), milliseconds.
    pub fn last_update_ms(&self) -> f64 {
        self.last_update_ms
    }

    /// Number of surfels with confidence at least `threshold`.
    pub fn count_stable(&self, threshold: f32) -> usize {
        self.surfels.iter().filter(|s| s.confidence >= threshold).count()
    }

    /// Adds surfels as they are (for tests and benchmarks that need a map of a given size).
    pub fn extend_from_slice(&mut self, surfels: &[Surfel]) {
        self.surfels.extend_from_slice(surfels);
    }

    /// The radial weight table of `camera` for `sigma` (rebuilt only when either changes).
    fn prepare_weights(&mut self, camera: &FusionCamera, sigma: f32) {
        let (w, h) = (camera.width(), camera.height());
        if self.weights.len() == w * h && self.weights_sigma == sigma {
            return;
        }
        let centre = [camera.model.intrinsics.cx as f32, camera.model.intrinsics.cy as f32];
        let inv_half_diag2 = 1.0 / (centre[0] * centre[0] + centre[1] * centre[1]).max(1.0);
        self.weights = (0..w * h)
            .map(|i| {
                let (u, v) = ((i % w) as f32, (i / w) as f32);
                let gamma2 = ((u - centre[0]).powi(2) + (v - centre[1]).powi(2)) * inv_half_diag2;
                (-gamma2 / (2.0 * sigma * sigma)).exp()
            })
            .collect();
        self.weights_sigma = sigma;
        self.meas = vec![Measurement::default(); w * h];
    }

    /// Fuses one frame taken at `t_world_cur` (`T_world_ir`). `pred` is the predicted view rendered at
    /// `t_world_pred` from this map as it is now (`None`: no prediction, every measurement makes a surfel).
    /// `status` is a per-pixel scratch buffer.
    ///
    /// Association is radius-aware: a measurement fuses into a surfel of the 3x3 index-map neighbourhood of
    /// its predicted pixel when it lies on the surfel's disc (within the depth-noise tolerance along the
    /// normal and 1.5 radii across it) with normals within `fuse_max_angle_rad`; of several, the laterally
    /// nearest; each surfel takes its laterally nearest measurement only. The tests run in the predicted
    /// camera's frame on the view's per-pixel surfel maps (contiguous rows) instead of on the surfels
    /// themselves (scattered over the map).
    #[allow(clippy::too_many_arguments)]
    pub fn fuse(
        &mut self,
        camera: &FusionCamera,
        m: &Measurements,
        pred: Option<&PredictedSurfels>,
        t_world_pred: &Isometry3<f64>,
        t_world_cur: &Isometry3<f64>,
        frame: u32,
        params: &FusionParams,
        status: &mut [u8],
    ) -> FuseStats {
        let (w, h) = (camera.width(), camera.height());
        self.prepare_weights(camera, params.weight_sigma);
        let cur = Rigid32::from_isometry(t_world_cur);
        let rel = Rigid32::from_isometry(&(t_world_pred.inverse() * t_world_cur));
        let cos_max = params.fuse_max_angle_rad.cos();
        let have_pred = pred.is_some();
        let empty = PredictedSurfels { index: &[], vertex: &[], normal: &[], radius: &[] };
        let pm = pred.unwrap_or(&empty);
        let f = 0.5 * (camera.levels[0].fx + camera.levels[0].fy);
        let radius_k = std::f32::consts::SQRT_2 / f;
        if self.claims.len() < self.surfels.len() {
            self.claims.resize_with(self.surfels.len(), || AtomicU64::new(u64::MAX));
        }
        let claims = &self.claims[..self.surfels.len()];
        let weights = &self.weights;
        let matched: usize = status
            .par_chunks_mut(w)
            .zip(self.meas.par_chunks_mut(w))
            .enumerate()
            .map(|(v, (row, mrow))| {
                let mut matched = 0;
                for (g, (rg, mg)) in row.chunks_mut(LANES).zip(mrow.chunks_mut(LANES)).enumerate() {
                    // The group's back-projection, move into the predicted view and projection lane by lane
                    // (vector code); the tests, with their scattered reads, per pixel.
                    let i0 = v * w + g * LANES;
                    let pc = camera.back_project_lanes(m.depth_m, i0, rg.len());
                    let (pp, pu, pv, projected) = camera.move_and_project_lanes(&rel, &pc);
                    for (l, (st, out)) in rg.iter_mut().zip(mg.iter_mut()).enumerate() {
                        let i = i0 + l;
                        let z = m.depth_m[i];
                        let n = m.normal[i];
                        if z <= 0.0 || !is_valid_normal(n) || n[2].abs() < MIN_ABS_NZ {
                            *st = STATUS_SKIP;
                            continue;
                        }
                        let pc = [pc[0][l], pc[1][l], pc[2][l]];
                        let meas = Measurement {
                            p: cur.apply(pc),
                            n: cur.rotate(n),
                            radius: radius_k * z / n[2].abs(),
                            weight: weights[i],
                        };
                        *out = meas;
                        if !have_pred {
                            *st = STATUS_NEW;
                            continue;
                        }
                        let tol = params.fuse_min_distance_m.max(3.0 * params.depth_noise_k * z * z);
                        // The measurement in the predicted view's camera frame.
                        let p_pred = [pp[0][l], pp[1][l], pp[2][l]];
                        let n_pred = rel.rotate(n);
                        let mut best: Option<(u32, u32)> = None;
                        if projected[l] {
                            let px = [pu[l], pv[l]];
                            if px[0] >= -0.5 && px[1] >= -0.5 {
                                let (cu, cv) = ((px[0] + 0.5) as i64, (px[1] + 0.5) as i64);
                                let check = |pu: i64, pv: i64| -> Option<(u32, u32)> {
                                    if pu < 0 || pv < 0 || pu >= w as i64 || pv >= h as i64 {
                                        return None;
                                    }
                                    let j = pv as usize * w + pu as usize;
                                    let s_idx = pm.index[j];
                                    if s_idx == NO_SURFEL {
                                        return None;
                                    }
                                    let sn = pm.normal[j];
                                    let d = sub(p_pred, pm.vertex[j]);
                                    let dn = dot(d, sn);
                                    if dn.abs() > tol || dot(n_pred, sn) < cos_max {
                                        return None;
                                    }
                                    let lat2 = (dot(d, d) - dn * dn).max(0.0);
                                    let reach = 1.5 * pm.radius[j].max(meas.radius);
                                    if lat2 > reach * reach {
                                        return None;
                                    }
                                    Some(((lat2.sqrt() * 1e5).min(4.0e9) as u32, s_idx))
                                };
                                best = check(cu, cv);
                                if best.is_none() {
                                    for (du, dv) in
                                        [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (1, -1), (-1, 1), (1, 1)]
                                    {
                                        if let Some(c) = check(cu + du, cv + dv) {
                                            if best.is_none_or(|(k, _)| c.0 < k) {
                                                best = Some(c);
                                            }
                                        }
                                    }
                                }
                            }
                        }
                        match best {
                            Some((key, s_idx)) => {
                                *st = STATUS_MATCHED;
                                matched += 1;
                                let claim = ((key as u64) << 32) | i as u64;
                                let c = &claims[s_idx as usize];
                                // A plain load first: most surfels are claimed once, and a failed compare is
                                // much cheaper than the locked read-modify-write.
                                if claim < c.load(Ordering::Relaxed) {
                                    c.fetch_min(claim, Ordering::Relaxed);
                                }
                            }
                            None => *st = STATUS_NEW,
                        }
                    }
                }
                matched
            })
            .sum();

        let t_update = std::time::Instant::now();
        let radius_growth = 1.1f32;
        let cap = params.label_histogram_cap;
        let meas = &self.meas;
        // Surfels in runs of UPDATE_RUN, each run in order; the measurement of the claim PREFETCH_AHEAD
        // surfels ahead is prefetched (claims follow the surfels' creation order, which interleaves frames,
        // so the measurements they name are scattered over the per-pixel buffer and missed the caches).
        let update = |s: &mut Surfel, c: &AtomicU64| -> usize {
            // Taking the claim also resets it for the next frame (a plain load first: most surfels are
            // not claimed, and a swap is a locked read-modify-write).
            let key = c.load(Ordering::Relaxed);
            if key == u64::MAX {
                return 0;
            }
            c.store(u64::MAX, Ordering::Relaxed);
            let i = (key & 0xffff_ffff) as usize;
            let meas = &meas[i];
            let c0 = s.confidence;
            let c1 = c0 + meas.weight;
            if meas.radius <= radius_growth * s.radius {
                let (a, b) = (c0 / c1, meas.weight / c1);
                for k in 0..3 {
                    s.position[k] = a * s.position[k] + b * meas.p[k];
                }
                let n = [
                    a * s.normal[0] + b * meas.n[0],
                    a * s.normal[1] + b * meas.n[1],
                    a * s.normal[2] + b * meas.n[2],
                ];
                let len = dot(n, n).sqrt();
                if len > 1e-6 {
                    s.normal = [n[0] / len, n[1] / len, n[2] / len];
                }
                s.radius = a * s.radius + b * meas.radius;
                if m.has_color {
                    let col = m.colors[i];
                    for (sc, &c) in s.color.iter_mut().zip(&col) {
                        *sc = (a * *sc as f32 + b * c as f32 + 0.5) as u8;
                    }
                }
            }
            s.confidence = c1;
            s.last_frame = frame;
            let label = m.labels[i];
            if label != NO_LABEL {
                s.vote_label(label, meas.weight, cap);
            }
            1
        };
        let updated: usize = self.surfels[..claims.len()]
            .par_chunks_mut(UPDATE_RUN)
            .zip(claims.par_chunks(UPDATE_RUN))
            .map(|(ss, cs)| {
                let mut n = 0;
                for (k, (s, c)) in ss.iter_mut().zip(cs).enumerate() {
                    if let Some(ahead) = cs.get(k + PREFETCH_AHEAD) {
                        let key = ahead.load(Ordering::Relaxed);
                        if key != u64::MAX {
                            prefetch(&meas[(key & 0xffff_ffff) as usize]);
                        }
                    }
                    n += update(s, c);
                }
                n
            })
            .sum();

        // New surfels, rows in parallel; rayon's collect keeps the row-major order of a serial scan.
        let before = self.surfels.len();
        let new: Vec<Surfel> = status
            .par_chunks(w)
            .enumerate()
            .flat_map_iter(|(v, row)| {
                row.iter().enumerate().filter(|(_, &st)| st == STATUS_NEW).map(move |(u, _)| v * w + u)
            })
            .map(|i| {
                let meas = &meas[i];
                let mut s = Surfel {
                    position: meas.p,
                    radius: meas.radius,
                    normal: meas.n,
                    confidence: meas.weight,
                    color: if m.has_color { m.colors[i] } else { [0; 3] },
                    label: NO_LABEL,
                    init_frame: frame,
                    last_frame: frame,
                    label_weights: [0.0; MAX_LABELS],
                };
                if m.labels[i] != NO_LABEL {
                    s.vote_label(m.labels[i], meas.weight, cap);
                }
                s
            })
            .collect();
        self.surfels.extend_from_slice(&new);
        self.last_update_ms = t_update.elapsed().as_secs_f64() * 1e3;
        FuseStats { matched, updated, created: self.surfels.len() - before, removed: 0 }
    }

    /// Removes surfels still below `confidence_threshold` more than `window` frames after their creation;
    /// returns how many went.
    ///
    /// Confidence only grows, so a surfel at or above the threshold stays forever: the leading run of such
    /// surfels is remembered and not scanned again. Surfels are kept in creation order and old unstable ones
    /// are gone, so that run reaches the youngest `window` frames' surfels and each call scans about those
    /// (and anything appended after them) instead of the whole map.
    pub fn remove_unstable(&mut self, frame: u32, confidence_threshold: f32, window: u64) -> usize {
        if self.stable_prefix.1.to_bits() != confidence_threshold.to_bits() {
            self.stable_prefix = (0, confidence_threshold);
        }
        let before = self.surfels.len();
        let mut first = self.stable_prefix.0.min(before);
        while first < before && self.surfels[first].confidence >= confidence_threshold {
            first += 1;
        }
        self.stable_prefix.0 = first;
        let keep = |s: &Surfel| {
            s.confidence >= confidence_threshold || (frame.saturating_sub(s.init_frame) as u64) <= window
        };
        let Some(offset) = self.surfels[first..].iter().position(|s| !keep(s)) else { return 0 };
        let mut kept = first + offset;
        for i in kept + 1..before {
            if keep(&self.surfels[i]) {
                self.surfels[kept] = self.surfels[i];
                kept += 1;
            }
        }
        self.surfels.truncate(kept);
        before - kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn surfel(init_frame: u32, confidence: f32) -> Surfel {
        Surfel {
            position: [0.0; 3],
            radius: 0.001,
            normal: [0.0, 0.0, -1.0],
            confidence,
            color: [0; 3],
            label: NO_LABEL,
            init_frame,
            last_frame: init_frame,
            label_weights: [0.0; MAX_LABELS],
        }
    }

    /// The remembered stable prefix removes exactly what a scan of the whole map removes, over frames where
    /// surfels are made, gain confidence and are padded with stable copies, and when the threshold changes.
    #[test]
    fn removal_with_the_stable_prefix_matches_a_full_scan() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut map = SurfelMap::new();
        let mut reference: Vec<Surfel> = Vec::new();
        let window = 5;
        for frame in 0..60u32 {
            let threshold = if frame < 40 { 10.0 } else { 12.0 };
            // Confidence grows on a random subset (as fusion does), then new surfels arrive.
            for (s, r) in map.surfels.iter_mut().zip(reference.iter_mut()) {
                if rng.random_bool(0.3) {
                    let w: f32 = rng.random_range(0.0..3.0);
                    s.confidence += w;
                    r.confidence += w;
                }
            }
            let new: Vec<Surfel> =
                (0..rng.random_range(0..200)).map(|_| surfel(frame, rng.random_range(0.0..12.0))).collect();
            map.surfels.extend_from_slice(&new);
            reference.extend_from_slice(&new);
            if frame % 17 == 3 {
                let pad: Vec<Surfel> = (0..50).map(|_| surfel(0, 20.0)).collect();
                map.extend_from_slice(&pad);
                reference.extend_from_slice(&pad);
            }
            let removed = map.remove_unstable(frame, threshold, window);
            let before = reference.len();
            reference.retain(|s| {
                s.confidence >= threshold || (frame.saturating_sub(s.init_frame) as u64) <= window
            });
            assert_eq!(removed, before - reference.len(), "frame {frame}");
            assert_eq!(map.surfels, reference, "frame {frame}");
        }
        assert!(map.stable_prefix.0 > 0, "the prefix never advanced: the test exercises nothing");
    }
}
