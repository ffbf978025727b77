//! Edge-preserving bilateral filter of depth images (ElasticFusion: 13x13 window, σ_s 4.5 px, σ_r 30 mm).
//!
//! Depth is in metres, 0 marks invalid pixels, which neither receive nor give weight. The range weight comes
//! from a lookup table (0.25 mm steps, cut at 3 σ_r), so the inner loop is loads, a table index and two
//! multiply-adds.

use rayon::prelude::*;

/// Table resolution of the range weight, metres per entry.
const LUT_STEP_M: f32 = 2.5e-4;

/// A bilateral filter with precomputed spatial and range weights.
#[derive(Clone, Debug)]
pub struct BilateralFilter {
    radius: usize,
    spatial: Vec<f32>,
    spatial_2d: Vec<f32>,
    range_lut: Vec<f32>,
    exact: bool,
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
        let n = (3.0 * sigma_m / LUT_STEP_M).ceil() as usize + 1;
        // The last entry is 0: every difference beyond 3 σ_r lands on it (the index is clamped), so the
        // inner loops have no branch.
        let range_lut = (0..=n)
            .map(|i| {
                let d = i as f32 * LUT_STEP_M;
                if i == n {
                    0.0
                } else {
                    (-(d * d) / (2.0 * sigma_m * sigma_m)).exp()
                }
            })
            .collect();
        Self { radius, spatial, spatial_2d, range_lut, exact }
    }

    /// Range weight of a depth difference `d` (metres) times the validity of the neighbour `neighbour`
    /// (0 for an invalid pixel), without branches.
    #[inline(always)]
    fn range_weight(&self, d: f32, neighbour: f32) -> f32 {
        let last = self.range_lut.len() - 1;
        // The saturating cast sends huge differences (and NaN) to a large index or 0; both are clamped.
        let i = ((d.abs() * (1.0 / LUT_STEP_M)) as usize).min(last);
        let valid = if neighbour > 0.0 { 1.0 } else { 0.0 };
        self.range_lut[i] * valid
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
        let r = self.radius as isize;
        // Rows.
        scratch.par_chunks_mut(width).enumerate().for_each(|(v, row_out)| {
            let row = &depth[v * width..(v + 1) * width];
            for (u, o) in row_out.iter_mut().enumerate() {
                let c = row[u];
                if c <= 0.0 {
                    *o = 0.0;
                    continue;
                }
                let (lo, hi) =
                    ((u as isize - r).max(0) as usize, (u as isize + r).min(width as isize - 1) as usize);
                let (mut sw, mut sd) = (0.0f32, 0.0f32);
                let spatial = &self.spatial[lo + self.radius - u..];
                for (&d, &ws) in row[lo..=hi].iter().zip(spatial) {
                    let w = ws * self.range_weight(d - c, d);
                    sw += w;
                    sd += w * d;
                }
                *o = sd / sw;
            }
        });
        // Columns, range weights against the original centre depth; rows of the window outer so the inner
        // loop runs along memory.
        let scratch = &*scratch;
        out.par_chunks_mut(width).enumerate().for_each_init(
            || (vec![0.0f32; width], vec![0.0f32; width]),
            |(sw, sd), (v, row_out)| {
                let (lo, hi) =
                    ((v as isize - r).max(0) as usize, (v as isize + r).min(height as isize - 1) as usize);
                let centre = &depth[v * width..(v + 1) * width];
                sw.fill(0.0);
                sd.fill(0.0);
                for q in lo..=hi {
                    let ws = self.spatial[q + self.radius - v];
                    let src = &scratch[q * width..(q + 1) * width];
                    for (((a, b), &d), &c) in sw.iter_mut().zip(sd.iter_mut()).zip(src).zip(centre) {
                        let w = ws * self.range_weight(d - c, d);
                        *a += w;
                        *b += w * d;
                    }
                }
                for (((o, &c), &a), &b) in row_out.iter_mut().zip(centre).zip(sw.iter()).zip(sd.iter()) {
                    *o = if c > 0.0 { b / a } else { 0.0 };
                }
            },
        );
    }

    fn apply_exact(&self, depth: &[f32], width: usize, height: usize, out: &mut [f32]) {
        let r = self.radius as isize;
        let k = 2 * self.radius + 1;
        out.par_chunks_mut(width).enumerate().for_each(|(v, row_out)| {
            let (vlo, vhi) =
                ((v as isize - r).max(0) as usize, (v as isize + r).min(height as isize - 1) as usize);
            for (u, o) in row_out.iter_mut().enumerate() {
                let c = depth[v * width + u];
                if c <= 0.0 {
                    *o = 0.0;
                    continue;
                }
                let (ulo, uhi) =
                    ((u as isize - r).max(0) as usize, (u as isize + r).min(width as isize - 1) as usize);
                let (mut sw, mut sd) = (0.0f32, 0.0f32);
                for q in vlo..=vhi {
                    let srow = &self.spatial_2d[(q + self.radius - v) * k..];
                    let drow = &depth[q * width..];
                    for p in ulo..=uhi {
                        let d = drow[p];
                        let w = srow[p + self.radius - u] * self.range_weight(d - c, d);
                        sw += w;
                        sd += w * d;
                    }
                }
                *o = sd / sw;
            }
        });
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
