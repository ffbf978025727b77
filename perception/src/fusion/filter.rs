//! Edge-preserving bilateral filter of depth images (ElasticFusion: 13x13 window, σ_s 4.5 px, σ_r 30 mm).
//!
//! Depth is in metres, 0 marks invalid pixels, which neither receive nor give weight. The range weight
//! exp(-d²/2σ_r²) is cut at 3 σ_r and evaluated in registers (`exp(-e) = (exp(-e/16))^16`, a degree-5
//! polynomial then four squarings: relative error below 2e-5) instead of a table, so that the inner loops
//! run over many pixels at once with no gathers: both passes of the separable filter loop over the window
//! taps outside and along the image row inside, with the row zero-padded by the window radius so that the
//! borders need no branches. Where the CPU has AVX2 (detected at run time) those loops are compiled for it
//! as well, 8 pixels an instruction instead of SSE2's 4.

use rayon::prelude::*;

/// Range exponent `d²/2σ_r²` at the cut (3 σ_r).
const CUT_EXPONENT: f32 = 4.5;

/// Range weight of a depth difference `diff` (metres) for `k = 1/2σ_r²`, before the neighbour's validity:
/// `exp(-diff²k)` below the cut, 0 beyond it, without branches or table look-ups. Symmetric in `diff`
/// (`diff²` is the same for `-diff`).
#[inline(always)]
fn pair_weight(diff: f32, k: f32) -> f32 {
    let e = diff * diff * k;
    let y = e.min(CUT_EXPONENT) * (1.0 / 16.0);
    // exp(-y), y in [0, 0.28]: Taylor to degree 5 (error < 7e-7 relative), then raised to the 16th power.
    let mut p = 1.0 - y * (1.0 - y * (0.5 - y * (1.0 / 6.0 - y * (1.0 / 24.0 - y * (1.0 / 120.0)))));
    p *= p;
    p *= p;
    p *= p;
    p *= p;
    if e < CUT_EXPONENT {
        p
    } else {
        0.0
    }
}

/// Range weight of a depth difference `diff` (metres) for `k = 1/2σ_r²`, times the validity of the
/// neighbour depth `neighbour` (0 when invalid), without branches or table look-ups.
#[inline(always)]
fn range_weight(diff: f32, neighbour: f32, k: f32) -> f32 {
    let p = pair_weight(diff, k);
    if neighbour > 0.0 {
        p
    } else {
        0.0
    }
}

/// One window tap along a row: `sw += ws·w`, `sd += ws·w·d` with `w` the range weight of each pixel's
/// neighbour depth `src` against its centre depth `centre`.
#[inline(always)]
fn tap(ws: f32, src: &[f32], centre: &[f32], k: f32, sw: &mut [f32], sd: &mut [f32]) {
    for (((a, b), &d), &c) in sw.iter_mut().zip(sd.iter_mut()).zip(src).zip(centre) {
        let w = ws * range_weight(d - c, d, k);
        *a += w;
        *b += w * d;
    }
}

/// [`tap`] compiled for AVX2 (8 pixels per instruction instead of SSE2's 4).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn tap_avx2(ws: f32, src: &[f32], centre: &[f32], k: f32, sw: &mut [f32], sd: &mut [f32]) {
    tap(ws, src, centre, k, sw, sd)
}

/// One tap of the row pass from weights computed before: `sw += w`, `sd += w·d` with `w = ws·pair` where
/// the neighbour depth `src` is valid (the same sums as [`tap`]: `ws·0 = 0`).
#[inline(always)]
fn tap_with_weights(ws: f32, src: &[f32], pair: &[f32], sw: &mut [f32], sd: &mut [f32]) {
    for (((a, b), &d), &p) in sw.iter_mut().zip(sd.iter_mut()).zip(src).zip(pair) {
        let w = if d > 0.0 { ws * p } else { 0.0 };
        *a += w;
        *b += w * d;
    }
}

/// The row pass of the separable filter over one row: the same sums, tap by tap in window order, as
/// [`tap`] over the row padded with `r` invalid pixels, but each pair of pixels `o` apart gets its range
/// weight once, for both of them (it depends on the squared depth difference only), so the polynomial
/// runs `r` times per pixel instead of `2r + 1`. Taps that would read the padding add zero and are left out.
/// `pairs` holds `r` rows of `row.len()` weights; `sw`, `sd` are the row's sums, zeroed here.
#[inline(always)]
fn row_pass(spatial: &[f32], row: &[f32], k: f32, pairs: &mut [f32], sw: &mut [f32], sd: &mut [f32]) {
    let w = row.len();
    let r = spatial.len() / 2;
    for (o, pair) in (1..=r).zip(pairs.chunks_exact_mut(w)) {
        if o >= w {
            break;
        }
        // pair[u]: pixels u and u + o.
        for ((p, &c), &d) in pair.iter_mut().zip(&row[..w - o]).zip(&row[o..]) {
            *p = pair_weight(d - c, k);
        }
    }
    sw.fill(0.0);
    sd.fill(0.0);
    for (t, &ws) in spatial.iter().enumerate() {
        if t == r {
            tap(ws, row, row, k, sw, sd);
            continue;
        }
        let o = t.abs_diff(r);
        if o >= w {
            continue;
        }
        let pair = &pairs[(o - 1) * w..(o - 1) * w + w - o];
        if t < r {
            // Neighbour u - o of pixel u, for u >= o.
            tap_with_weights(ws, &row[..w - o], pair, &mut sw[o..], &mut sd[o..]);
        } else {
            // Neighbour u + o of pixel u, for u < w - o.
            tap_with_weights(ws, &row[o..], pair, &mut sw[..w - o], &mut sd[..w - o]);
        }
    }
}

/// [`row_pass`] compiled for AVX2.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn row_pass_avx2(
    spatial: &[f32],
    row: &[f32],
    k: f32,
    pairs: &mut [f32],
    sw: &mut [f32],
    sd: &mut [f32],
) {
    row_pass(spatial, row, k, pairs, sw, sd)
}

/// The filtered row: `sd / sw` where the centre is valid, 0 elsewhere.
#[inline(always)]
fn finish(centre: &[f32], sw: &[f32], sd: &[f32], out: &mut [f32]) {
    for (((o, &c), &a), &b) in out.iter_mut().zip(centre).zip(sw).zip(sd) {
        *o = if c > 0.0 { b / a } else { 0.0 };
    }
}

/// A bilateral filter with precomputed spatial weights.
#[derive(Clone, Debug)]
pub struct BilateralFilter {
    radius: usize,
    spatial: Vec<f32>,
    spatial_2d: Vec<f32>,
    /// 1 / 2σ_r², 1/m².
    range_k: f32,
    exact: bool,
    /// The CPU has AVX2 (checked once, at construction).
    avx2: bool,
}

impl BilateralFilter {
    /// A filter of half-window `radius` pixels (6 → 13x13), spatial sigma `sigma_px` pixels, range sigma
    /// `sigma_m` metres. `exact` selects the full 2-D kernel; otherwise rows then columns (the separable
    /// approximation over the same window).
    pub fn new(radius: usize, sigma_px: f32, sigma_m: f32, exact: bool) -> Self {
        let r = radius as i32;
        let spatial: Vec<f32> =
            (-r..=r).map(|d| (-(d * d) as f32 / (2.0 * sigma_px * sigma_px)).exp()).collect();
        let mut spatial_2d = Vec::with_capacity(spatial.len() * spatial.len());
        for wy in &spatial {
            for wx in &spatial {
                spatial_2d.push(wx * wy);
            }
        }
        let avx2 = super::simd::has_avx2();
        Self { radius, spatial, spatial_2d, range_k: 1.0 / (2.0 * sigma_m * sigma_m), exact, avx2 }
    }

    /// [`tap`] with the widest instructions the CPU has.
    #[inline]
    fn tap(&self, ws: f32, src: &[f32], centre: &[f32], sw: &mut [f32], sd: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is true only when the CPU reported AVX2.
            unsafe { tap_avx2(ws, src, centre, self.range_k, sw, sd) };
            return;
        }
        tap(ws, src, centre, self.range_k, sw, sd)
    }

    /// [`row_pass`] with the widest instructions the CPU has.
    #[inline]
    fn row_pass(&self, row: &[f32], pairs: &mut [f32], sw: &mut [f32], sd: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is true only when the CPU reported AVX2.
            unsafe { row_pass_avx2(&self.spatial, row, self.range_k, pairs, sw, sd) };
            return;
        }
        row_pass(&self.spatial, row, self.range_k, pairs, sw, sd)
    }

    /// Filters `depth` (metres, row-major `width` x `height`, 0 invalid) into `out`; `scratch` holds the
    /// intermediate rows of the separable pass. All three must have `width * height` entries.
    pub fn apply(&self, depth: &[f32], width: usize, height: usize, scratch: &mut [f32], out: &mut [f32]) {
        assert!(depth.len() == width * height && out.len() == depth.len() && scratch.len() == depth.len());
        if self.radius == 0 {
            out.copy_from_slice(depth);
            return;
        }
        if self.exact {
            self.apply_exact(depth, width, height, out);
            return;
        }
        let r = self.radius;
        // Rows: per tap, one pass along the row, with each pair's range weight computed once.
        scratch.par_chunks_mut(width).enumerate().for_each_init(
            || (vec![0.0f32; r * width], vec![0.0f32; width], vec![0.0f32; width]),
            |(pairs, sw, sd), (v, row_out)| {
                let row = &depth[v * width..(v + 1) * width];
                self.row_pass(row, pairs, sw, sd);
                finish(row, sw, sd, row_out);
            },
        );
        // Columns, range weights against the original centre depth; rows of the window outer so the inner
        // loop runs along memory.
        let scratch = &*scratch;
        out.par_chunks_mut(width).enumerate().for_each_init(
            || (vec![0.0f32; width], vec![0.0f32; width]),
            |(sw, sd), (v, row_out)| {
                let (lo, hi) = (v.saturating_sub(r), (v + r).min(height - 1));
                let centre = &depth[v * width..(v + 1) * width];
                sw.fill(0.0);
                sd.fill(0.0);
                for q in lo..=hi {
                    self.tap(self.spatial[q + r - v], &scratch[q * width..(q + 1) * width], centre, sw, sd);
                }
                finish(centre, sw, sd, row_out);
            },
        );
    }

    fn apply_exact(&self, depth: &[f32], width: usize, height: usize, out: &mut [f32]) {
        let r = self.radius;
        let n = 2 * r + 1;
        // As the separable passes: per window tap (dy, dx), one pass along the row of padded depths.
        out.par_chunks_mut(width).enumerate().for_each_init(
            || (vec![0.0f32; width + 2 * r], vec![0.0f32; width], vec![0.0f32; width]),
            |(pad, sw, sd), (v, row_out)| {
                let centre = &depth[v * width..(v + 1) * width];
                sw.fill(0.0);
                sd.fill(0.0);
                for q in v.saturating_sub(r)..=(v + r).min(height - 1) {
                    pad[r..r + width].copy_from_slice(&depth[q * width..(q + 1) * width]);
                    let srow = &self.spatial_2d[(q + r - v) * n..(q + r - v + 1) * n];
                    for (t, &ws) in srow.iter().enumerate() {
                        self.tap(ws, &pad[t..t + width], centre, sw, sd);
                    }
                }
                finish(centre, sw, sd, row_out);
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn noisy_step(w: usize, h: usize) -> Vec<f32> {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        (0..w * h)
            .map(|i| {
                let u = i % w;
                let base = if u < w / 2 { 1.0 } else { 1.5 };
                if i % 37 == 0 {
                    0.0
                } else {
                    base + rng.random_range(-0.004..0.004)
                }
            })
            .collect()
    }

    /// The 2-D bilateral filter written out directly with `f32::exp`, for reference.
    fn reference(d: &[f32], w: usize, h: usize, r: usize, sigma_px: f32, sigma_m: f32) -> Vec<f32> {
        let mut out = vec![0.0; w * h];
        for v in 0..h {
            for u in 0..w {
                let c = d[v * w + u];
                if c <= 0.0 {
                    continue;
                }
                let (mut sw, mut sd) = (0.0f64, 0.0f64);
                for q in v.saturating_sub(r)..=(v + r).min(h - 1) {
                    for p in u.saturating_sub(r)..=(u + r).min(w - 1) {
                        let x = d[q * w + p];
                        let diff = x - c;
                        if x <= 0.0 || diff.abs() >= 3.0 * sigma_m {
                            continue;
                        }
                        let (du, dv) = (p as f32 - u as f32, q as f32 - v as f32);
                        let ws = (-(du * du + dv * dv) / (2.0 * sigma_px * sigma_px)).exp();
                        let wr = (-(diff * diff) / (2.0 * sigma_m * sigma_m)).exp();
                        sw += (ws * wr) as f64;
                        sd += (ws * wr * x) as f64;
                    }
                }
                out[v * w + u] = (sd / sw) as f32;
            }
        }
        out
    }

    /// The separable filter's row pass as first written: every tap over the row padded with invalid pixels.
    fn row_pass_padded(f: &BilateralFilter, row: &[f32]) -> Vec<f32> {
        let (w, r) = (row.len(), f.radius);
        let mut pad = vec![0.0f32; w + 2 * r];
        pad[r..r + w].copy_from_slice(row);
        let (mut sw, mut sd, mut out) = (vec![0.0f32; w], vec![0.0f32; w], vec![0.0f32; w]);
        for (t, &ws) in f.spatial.iter().enumerate() {
            f.tap(ws, &pad[t..t + w], row, &mut sw, &mut sd);
        }
        finish(row, &sw, &sd, &mut out);
        out
    }

    #[test]
    fn row_pass_with_shared_pair_weights_matches_the_padded_taps_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let f = BilateralFilter::new(6, 4.5, 0.03, false);
        for w in [640usize, 37, 7, 6, 3, 1] {
            // Noise, holes and steps on both sides of the 3 σ_r cut.
            let row: Vec<f32> = (0..w)
                .map(|u| {
                    if rng.random_bool(0.1) {
                        0.0
                    } else {
                        1.0 + 0.002 * u as f32
                            + if (u / 5) % 2 == 0 { 0.0 } else { [0.05, 0.2][u % 2] }
                            + rng.random_range(-0.01..0.01)
                    }
                })
                .collect();
            let want = row_pass_padded(&f, &row);
            let (mut pairs, mut sw, mut sd) = (vec![0.0f32; 6 * w], vec![0.0f32; w], vec![0.0f32; w]);
            let mut got = vec![0.0f32; w];
            f.row_pass(&row, &mut pairs, &mut sw, &mut sd);
            finish(&row, &sw, &sd, &mut got);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "width {w}");
        }
    }

    #[test]
    fn exact_filter_matches_the_direct_formula() {
        let (w, h) = (50, 37);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        // A slanted surface with noise, holes and a 5 cm step (inside the 3 σ_r cut, so it is blended).
        let d: Vec<f32> = (0..w * h)
            .map(|i| {
                let (u, v) = (i % w, i / w);
                if rng.random_bool(0.05) {
                    0.0
                } else {
                    1.2 + 0.002 * u as f32
                        + 0.001 * v as f32
                        + if u > 30 { 0.05 } else { 0.0 }
                        + rng.random_range(-0.005..0.005)
                }
            })
            .collect();
        let want = reference(&d, w, h, 6, 4.5, 0.03);
        let f = BilateralFilter::new(6, 4.5, 0.03, true);
        let (mut s, mut o) = (vec![0.0; w * h], vec![0.0; w * h]);
        f.apply(&d, w, h, &mut s, &mut o);
        for (i, (&a, &b)) in want.iter().zip(&o).enumerate() {
            assert!((a - b).abs() < 2e-6, "pixel {i}: {a} vs {b}");
        }
    }

    #[test]
    fn smooths_noise_keeps_edges_and_holes() {
        let (w, h) = (64, 48);
        let d = noisy_step(w, h);
        for exact in [false, true] {
            let f = BilateralFilter::new(6, 4.5, 0.03, exact);
            let (mut s, mut o) = (vec![0.0; w * h], vec![0.0; w * h]);
            f.apply(&d, w, h, &mut s, &mut o);
            let err = |img: &[f32]| {
                let mut e = 0.0f64;
                let mut n = 0;
                for (i, &z) in img.iter().enumerate() {
                    if z > 0.0 {
                        let base = if i % w < w / 2 { 1.0 } else { 1.5 };
                        e += ((z - base) as f64).powi(2);
                        n += 1;
                    }
                }
                (e / n as f64).sqrt()
            };
            assert!(err(&o) < 0.35 * err(&d), "exact={exact}: {} vs {}", err(&o), err(&d));
            for (i, (&a, &b)) in d.iter().zip(&o).enumerate() {
                assert_eq!(a == 0.0, b == 0.0, "hole at {i}");
                // Pixels beside the step stay on their own side (no bleeding across 0.5 m).
                if b > 0.0 {
                    let base = if i % w < w / 2 { 1.0 } else { 1.5 };
                    assert!((b - base).abs() < 0.01);
                }
            }
        }
    }
}
