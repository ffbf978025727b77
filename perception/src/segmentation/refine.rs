//! Edge-aware refinement of the network's class probabilities with the colour guided filter (He, Sun and
//! Tang, "Guided Image Filtering", ECCV 2010 / TPAMI 2013), guided by the image the network saw.
//!
//! The network's output is smooth across object boundaries (a 320x240 decoder fed by 1/16-resolution
//! features); inside each `(2r+1)^2` window the filter fits every class probability as an affine function of
//! the pixel colour, `q = a·I + b`, and averages the fits of the windows covering a pixel, so probabilities
//! follow the colour edges of the image. The filter is linear in the probabilities, so the refined values of
//! a pixel still sum to one. [`GuidedFilter`] is its fast form (He and Sun 2015): the fits on the image
//! reduced by 2, evaluated with the full-size guide. On the held-out split it raises the shipped model's
//! mean IoU by 0.03 (models/MODEL_CARD.md); `training/segtrain/refine.py` is the same computation.

use rayon::prelude::*;

use super::postprocess::taps;

/// Parameters of the guided filter on class probabilities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuidedRefine {
    /// Window radius, network pixels (the window is `(2r+1)^2`, clipped at the image border).
    pub radius: usize,
    /// Regulariser ε of the per-window fit, in units of the guide's squared intensity (colours in 0..1):
    /// windows whose colour variance is well below ε are smoothed, those with stronger edges keep them.
    pub eps: f32,
    /// The fits are made on the image reduced by this factor (the fast guided filter; 1 = exact).
    pub subsample: usize,
}

impl GuidedRefine {
    /// The parameters the shipped model was tuned with (chosen on the training split; models/MODEL_CARD.md).
    pub const DEFAULT: GuidedRefine = GuidedRefine { radius: 11, eps: 1e-5, subsample: 2 };
}

impl Default for GuidedRefine {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// What the segmenter does to the network's output before the argmax.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refinement {
    /// Argmax of the logits as they are.
    None,
    /// Softmax, then the [`GuidedFilter`] guided by the network-size image.
    Guided(GuidedRefine),
}

impl Default for Refinement {
    /// The guided filter with [`GuidedRefine::DEFAULT`].
    fn default() -> Self {
        Self::Guided(GuidedRefine::DEFAULT)
    }
}

impl Refinement {
    /// Short description for logs and reports: `no refinement` or `guided filter r 11 eps 1e-5 fits at 1/2`.
    pub fn describe(&self) -> String {
        match self {
            Self::None => "no refinement".into(),
            Self::Guided(g) => {
                format!("guided filter r {} eps {:e} fits at 1/{}", g.radius, g.eps, g.subsample)
            }
        }
    }
}

impl std::str::FromStr for Refinement {
    type Err = String;

    /// `none`, `guided` (the default parameters) or `guided:R:EPS` (radius in network pixels, ε > 0).
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || {
            format!("unknown refinement `{s}` (expected `none`, `guided` or `guided:RADIUS:EPS`, e.g. guided:11:1e-5)")
        };
        match s {
            "none" => return Ok(Self::None),
            "guided" => return Ok(Self::default()),
            _ => {}
        }
        let rest = s.strip_prefix("guided:").ok_or_else(bad)?;
        let (r, e) = rest.split_once(':').ok_or_else(bad)?;
        let radius: usize = r.parse().map_err(|_| bad())?;
        let eps: f32 = e.parse().map_err(|_| bad())?;
        if !(eps > 0.0 && eps.is_finite()) {
            return Err(format!("refinement `{s}`: eps must be finite and > 0"));
        }
        Ok(Self::Guided(GuidedRefine { radius, eps, subsample: GuidedRefine::DEFAULT.subsample }))
    }
}

/// Four planes interleaved per pixel: one running-sum pass filters all four (a 128-bit add per pixel).
type Px4 = [f32; 4];

#[inline(always)]
fn add4(a: Px4, b: Px4) -> Px4 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

#[inline(always)]
fn sub4(a: Px4, b: Px4) -> Px4 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]]
}

/// Window means of four interleaved planes over each pixel's `(2r+1)^2` window clipped to the `w x h`
/// image (a border pixel averages only the pixels that exist). Two separable running-sum passes: the cost
/// does not depend on `r`. f32 sums of values in 0..1 over at most a few hundred steps stay within ~1e-7 of
/// the exact means, far below the regulariser ε the variances formed from them are compared with.
struct BoxFilter {
    w: usize,
    h: usize,
    r: usize,
    /// 1 / (clipped window width) per column, 1 / (clipped window height) per row.
    inv_nx: Vec<f32>,
    inv_ny: Vec<f32>,
    rows: Vec<Px4>,
    col: Vec<Px4>,
}

impl BoxFilter {
    fn new(w: usize, h: usize, r: usize) -> Self {
        let inv_n = |n: usize| -> Vec<f32> {
            (0..n).map(|i| 1.0 / ((i + r).min(n - 1) - i.saturating_sub(r) + 1) as f32).collect()
        };
        Self {
            w,
            h,
            r,
            inv_nx: inv_n(w),
            inv_ny: inv_n(h),
            rows: vec![[0.0; 4]; w * h],
            col: vec![[0.0; 4]; w],
        }
    }

    /// `out` = window means of `src` (both `w·h` pixels).
    fn mean(&mut self, src: &[Px4], out: &mut [Px4]) {
        let (w, h, r) = (self.w, self.h, self.r);
        // Horizontal window sums (the window of x is [x - r, x + r] clipped): x + r enters, x - r - 1 leaves;
        // in three runs so the middle one has no tests (and one add on the running sum's dependency chain).
        let (a_end, b_end) = ((r + 1).min(w), w.saturating_sub(r).max(r + 1).min(w));
        for (s, o) in src.chunks_exact(w).zip(self.rows.chunks_exact_mut(w)) {
            let mut acc = [0.0f32; 4];
            for v in &s[..r.min(w)] {
                acc = add4(acc, *v);
            }
            for x in 0..a_end {
                if x + r < w {
                    acc = add4(acc, s[x + r]);
                }
                o[x] = acc;
            }
            for x in a_end..b_end {
                acc = add4(acc, sub4(s[x + r], s[x - r - 1]));
                o[x] = acc;
            }
            for x in b_end..w {
                acc = sub4(acc, s[x - r - 1]);
                o[x] = acc;
            }
        }
        // Vertical window sums of the row sums, all columns at once, then the division by the window's area.
        let col = &mut self.col;
        col.fill([0.0; 4]);
        for row in self.rows.chunks_exact(w).take(r.min(h)) {
            col.iter_mut().zip(row).for_each(|(c, v)| *c = add4(*c, *v));
        }
        for y in 0..h {
            match (y + r < h, y > r) {
                (true, true) => {
                    let add = &self.rows[(y + r) * w..(y + r + 1) * w];
                    let sub = &self.rows[(y - r - 1) * w..(y - r) * w];
                    col.iter_mut().zip(add).zip(sub).for_each(|((c, a), s)| *c = add4(*c, sub4(*a, *s)));
                }
                (true, false) => {
                    let add = &self.rows[(y + r) * w..(y + r + 1) * w];
                    col.iter_mut().zip(add).for_each(|(c, v)| *c = add4(*c, *v));
                }
                (false, true) => {
                    let sub = &self.rows[(y - r - 1) * w..(y - r) * w];
                    col.iter_mut().zip(sub).for_each(|(c, v)| *c = sub4(*c, *v));
                }
                (false, false) => {}
            }
            let iy = self.inv_ny[y];
            for ((o, c), ix) in out[y * w..(y + 1) * w].iter_mut().zip(col.iter()).zip(&self.inv_nx) {
                let k = ix * iy;
                *o = [c[0] * k, c[1] * k, c[2] * k, c[3] * k];
            }
        }
    }
}

/// Per-class buffers of the filter (at the coefficients' resolution).
struct ClassScratch {
    boxf: BoxFilter,
    /// (p, I0·p, I1·p, I2·p), then the fit (a0, a1, a2, b).
    stats: Vec<Px4>,
    /// Window means of `stats`.
    means: Vec<Px4>,
    /// The reduced probabilities.
    p_low: Vec<f32>,
    /// One row of the means interpolated between two coefficient rows.
    row: Vec<Px4>,
}

/// The colour guided filter for one image size and parameter set, with its buffers (reused across calls).
///
/// It is the *fast* guided filter (He and Sun 2015): the per-window fits are made on the guide and the
/// probabilities reduced by an `s x s` box mean (`s = `[`GuidedRefine::subsample`], the radius divided by
/// `s`), their window means are interpolated bilinearly back to the full size, and `q = mean(a)·I +
/// mean(b)` is evaluated with the full-size guide, so edges stay at full resolution while the box filters
/// run on `1/s²` of the pixels.
pub struct GuidedFilter {
    w: usize,
    h: usize,
    params: GuidedRefine,
    /// Reduction factor and the reduced size.
    s: usize,
    wl: usize,
    hl: usize,
    classes: Vec<ClassScratch>,
    guide_boxf: [BoxFilter; 3],
    /// Reduced guide, planes (wl·hl each).
    guide_low: [Vec<f32>; 3],
    /// Guide moments per reduced pixel: (I0, I1, I2, I0²), (I0I1, I0I2, I1², I1I2), (I2², 0, 0, 0), then their
    /// window means.
    moments: [Vec<Px4>; 3],
    moment_means: [Vec<Px4>; 3],
    /// Per reduced pixel: (Σ + εI)⁻¹ (6 entries) of the window's colours (their means are lanes 0..3 of
    /// `moment_means[0]`).
    inv: Vec<[f32; 6]>,
    /// Full-size column and row taps into the reduced grid.
    taps_x: Vec<(usize, usize, f32)>,
    taps_y: Vec<(usize, usize, f32)>,
}

impl std::fmt::Debug for GuidedFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GuidedFilter")
            .field("w", &self.w)
            .field("h", &self.h)
            .field("params", &self.params)
            .field("s", &self.s)
            .finish()
    }
}

/// `s x s` box mean of a `w x h` plane (`w`, `h` multiples of `s`) into `out` (`w/s x h/s`).
fn reduce(src: &[f32], w: usize, s: usize, out: &mut [f32]) {
    let wl = w / s;
    let k = 1.0 / (s * s) as f32;
    if s == 2 {
        // The shipped case, as straight pair sums.
        for (y, o) in out.chunks_exact_mut(wl).enumerate() {
            let (r0, r1) = (&src[2 * y * w..(2 * y + 1) * w], &src[(2 * y + 1) * w..(2 * y + 2) * w]);
            for ((v, a), b) in o.iter_mut().zip(r0.chunks_exact(2)).zip(r1.chunks_exact(2)) {
                *v = (a[0] + a[1] + b[0] + b[1]) * k;
            }
        }
        return;
    }
    for (y, o) in out.chunks_exact_mut(wl).enumerate() {
        o.fill(0.0);
        for dy in 0..s {
            let row = &src[(y * s + dy) * w..(y * s + dy + 1) * w];
            for (v, blk) in o.iter_mut().zip(row.chunks_exact(s)) {
                *v += blk.iter().sum::<f32>();
            }
        }
        o.iter_mut().for_each(|v| *v *= k);
    }
}

impl GuidedFilter {
    /// A filter for `w x h` images (the reduction falls back to 1 where `s` does not divide both sides).
    pub fn new(w: usize, h: usize, params: GuidedRefine) -> Self {
        let s = params.subsample.max(1);
        let s = if w.is_multiple_of(s) && h.is_multiple_of(s) && w >= s && h >= s { s } else { 1 };
        let (wl, hl) = (w / s, h / s);
        let nl = wl * hl;
        let r = params.radius / s;
        Self {
            w,
            h,
            params,
            s,
            wl,
            hl,
            classes: Vec::new(),
            guide_boxf: std::array::from_fn(|_| BoxFilter::new(wl, hl, r)),
            guide_low: std::array::from_fn(|_| vec![0.0; nl]),
            moments: std::array::from_fn(|_| vec![[0.0; 4]; nl]),
            moment_means: std::array::from_fn(|_| vec![[0.0; 4]; nl]),
            inv: vec![[0.0; 6]; nl],
            taps_x: (0..w).map(|x| taps(x as u32, s as u32, wl as u32)).collect(),
            taps_y: (0..h).map(|y| taps(y as u32, s as u32, hl as u32)).collect(),
        }
    }

    /// Refines `probs` (`c` planes of `w x h` class probabilities, row-major, summing to one per pixel) in
    /// place, guided by `guide` (the three colour planes, 0..1).
    ///
    /// The first `c - 1` classes are filtered, in parallel; the last is one minus their sum, which is what
    /// filtering it would give (the filter is linear and maps the constant 1 to 1).
    pub fn apply(&mut self, guide: [&[f32]; 3], probs: &mut [f32], c: usize) {
        let (w, h, s, wl, hl) = (self.w, self.h, self.s, self.wl, self.hl);
        let (n, nl) = (w * h, wl * hl);
        assert!(c >= 1 && probs.len() == c * n && guide.iter().all(|g| g.len() == n), "plane sizes");
        if c == 1 || n == 0 {
            return;
        }
        let eps = self.params.eps;
        for (g, low) in guide.iter().zip(self.guide_low.iter_mut()) {
            reduce(g, w, s, low);
        }
        let [m0, m1, m2] = &mut self.moments;
        let [g0, g1, g2] = &self.guide_low;
        for (((((a, b), t), &x), &y), &z) in
            m0.iter_mut().zip(m1.iter_mut()).zip(m2.iter_mut()).zip(g0).zip(g1).zip(g2)
        {
            *a = [x, y, z, x * x];
            *b = [x * y, x * z, y * y, y * z];
            *t = [z * z, 0.0, 0.0, 0.0];
        }
        self.moments
            .par_iter()
            .zip(self.moment_means.par_iter_mut())
            .zip(self.guide_boxf.par_iter_mut())
            .for_each(|((src, dst), boxf)| boxf.mean(src, dst));
        // Per reduced pixel the inverse of the window's regularised colour covariance.
        let [a0, a1, a2] = &self.moment_means;
        for (((iv, p), q), t) in self.inv.iter_mut().zip(a0).zip(a1).zip(a2) {
            let m = [p[0], p[1], p[2]];
            let s00 = p[3] - m[0] * m[0] + eps;
            let s01 = q[0] - m[0] * m[1];
            let s02 = q[1] - m[0] * m[2];
            let s11 = q[2] - m[1] * m[1] + eps;
            let s12 = q[3] - m[1] * m[2];
            let s22 = t[0] - m[2] * m[2] + eps;
            // Adjugate / determinant; Σ is positive semi-definite, so Σ + εI is positive definite.
            let c00 = s11 * s22 - s12 * s12;
            let c01 = s02 * s12 - s01 * s22;
            let c02 = s01 * s12 - s02 * s11;
            let c11 = s00 * s22 - s02 * s02;
            let c12 = s01 * s02 - s00 * s12;
            let c22 = s00 * s11 - s01 * s01;
            let k = 1.0 / (s00 * c00 + s01 * c01 + s02 * c02);
            *iv = [c00 * k, c01 * k, c02 * k, c11 * k, c12 * k, c22 * k];
        }
        let r = self.params.radius / s;
        while self.classes.len() < c - 1 {
            self.classes.push(ClassScratch {
                boxf: BoxFilter::new(wl, hl, r),
                stats: vec![[0.0; 4]; nl],
                means: vec![[0.0; 4]; nl],
                p_low: vec![0.0; nl],
                row: vec![[0.0; 4]; wl],
            });
        }
        let (mean_i, inv, low) = (&self.moment_means[0], &self.inv, &self.guide_low);
        let (taps_x, taps_y) = (&self.taps_x, &self.taps_y);
        let (filtered, last) = probs.split_at_mut((c - 1) * n);
        filtered.par_chunks_mut(n).zip(self.classes.par_iter_mut()).for_each(|(p, cs)| {
            // The reduced probabilities and their products with the reduced guide.
            reduce(p, w, s, &mut cs.p_low);
            for ((((st, &v), &x), &y), &z) in
                cs.stats.iter_mut().zip(&cs.p_low).zip(&low[0]).zip(&low[1]).zip(&low[2])
            {
                *st = [v, x * v, y * v, z * v];
            }
            cs.boxf.mean(&cs.stats, &mut cs.means);
            // The window's fit: a = (Σ + εI)⁻¹ cov(I, p), b = mean(p) - a·mean(I); (a0, a1, a2, b) per pixel
            // (`m`: the window's mean colour in lanes 0..3).
            for (((st, sm), m), v) in cs.stats.iter_mut().zip(&cs.means).zip(mean_i).zip(inv) {
                let cov = [sm[1] - m[0] * sm[0], sm[2] - m[1] * sm[0], sm[3] - m[2] * sm[0]];
                let a0 = v[0] * cov[0] + v[1] * cov[1] + v[2] * cov[2];
                let a1 = v[1] * cov[0] + v[3] * cov[1] + v[4] * cov[2];
                let a2 = v[2] * cov[0] + v[4] * cov[1] + v[5] * cov[2];
                *st = [a0, a1, a2, sm[0] - a0 * m[0] - a1 * m[1] - a2 * m[2]];
            }
            cs.boxf.mean(&cs.stats, &mut cs.means);
            // q = mean(a)·I + mean(b), the means interpolated to the full size and the full-size guide.
            let row = &mut cs.row;
            let (f0, f1, f2) = (&guide[0][..n], &guide[1][..n], &guide[2][..n]);
            for (y, &(y0, y1, fy)) in taps_y.iter().enumerate() {
                let (r0, r1) = (&cs.means[y0 * wl..(y0 + 1) * wl], &cs.means[y1 * wl..(y1 + 1) * wl]);
                for ((o, a), b) in row.iter_mut().zip(r0).zip(r1) {
                    *o = [0, 1, 2, 3].map(|k| a[k] + fy * (b[k] - a[k]));
                }
                let span = y * w..(y + 1) * w;
                let out = &mut p[span.clone()];
                for ((((q, &(x0, x1, fx)), &i0), &i1), &i2) in
                    out.iter_mut().zip(taps_x).zip(&f0[span.clone()]).zip(&f1[span.clone()]).zip(&f2[span])
                {
                    let (a, b) = (row[x0], row[x1]);
                    let m = [0, 1, 2, 3].map(|k| a[k] + fx * (b[k] - a[k]));
                    *q = m[0] * i0 + m[1] * i1 + m[2] * i2 + m[3];
                }
            }
        });
        for (i, q) in last.iter_mut().enumerate() {
            let mut sum = 0.0;
            for k in 0..c - 1 {
                sum += filtered[k * n + i];
            }
            *q = 1.0 - sum;
        }
    }
}

/// e^x for x <= 0 (the softmax's shifted logits), to within ~1e-5 relative (the f32 rounding of x·log2 e
/// for large |x|): 2^(x·log2 e) split into an integer power (the exponent bits) and a degree-6 polynomial of
/// the fraction in [-0.5, 0.5]. SSE2 arithmetic only (the rounding by the 1.5·2^23 trick, no `floor`), so
/// the softmax loops vectorise where libm's `expf` is a call per value; below -87 it returns 0.
#[inline(always)]
fn exp_nonpositive(x: f32) -> f32 {
    const ROUND: f32 = 12_582_912.0; // 1.5 · 2^23: adding and subtracting it rounds to the nearest integer
    let t = (x * std::f32::consts::LOG2_E).max(-126.0);
    let k = (t + ROUND) - ROUND;
    let y = (t - k) * std::f32::consts::LN_2; // |y| <= ln 2 / 2
    let p = 1.0
        + y * (1.0 + y * (0.5 + y * (1.0 / 6.0 + y * (1.0 / 24.0 + y * (1.0 / 120.0 + y * (1.0 / 720.0))))));
    let scale = f32::from_bits((((k as i32) + 127) as u32) << 23);
    if x < -87.0 {
        0.0
    } else {
        p * scale
    }
}

/// Softmax over the `c` planes of `logits` (`[1, c, h, w]` row-major, `n = w·h` pixels), in place, runs of
/// pixels in parallel.
pub fn softmax_planes(logits: &mut [f32], c: usize, n: usize) {
    assert_eq!(logits.len(), c * n, "plane sizes");
    const RUN: usize = 2048;
    // Job j holds pixels j·RUN.. of every plane.
    let mut jobs: Vec<Vec<&mut [f32]>> = Vec::new();
    for plane in logits.chunks_mut(n.max(1)) {
        for (j, run) in plane.chunks_mut(RUN).enumerate() {
            if jobs.len() <= j {
                jobs.push(Vec::with_capacity(c));
            }
            jobs[j].push(run);
        }
    }
    jobs.into_par_iter().for_each(|mut planes| {
        let Some(first) = planes.first() else { return };
        // Plane by plane over the run, so each loop is a straight pass over contiguous values.
        let mut m = first.to_vec();
        for p in &planes[1..] {
            m.iter_mut().zip(p.iter()).for_each(|(m, &v)| *m = m.max(v));
        }
        let mut sum = vec![0.0f32; m.len()];
        for p in planes.iter_mut() {
            for ((v, &m), s) in p.iter_mut().zip(&m).zip(sum.iter_mut()) {
                *v = exp_nonpositive(*v - m);
                *s += *v;
            }
        }
        sum.iter_mut().for_each(|s| *s = 1.0 / *s);
        for p in planes.iter_mut() {
            p.iter_mut().zip(&sum).for_each(|(v, &k)| *v *= k);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_mean(src: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
        let mut out = vec![0.0; w * h];
        for y in 0..h {
            for x in 0..w {
                let (mut s, mut k) = (0.0f64, 0.0f64);
                for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
                    for xx in x.saturating_sub(r)..=(x + r).min(w - 1) {
                        s += src[yy * w + xx] as f64;
                        k += 1.0;
                    }
                }
                out[y * w + x] = (s / k) as f32;
            }
        }
        out
    }

    #[test]
    fn box_mean_equals_the_clipped_window_average() {
        let (w, h) = (23, 17);
        let src: Vec<f32> = (0..w * h).map(|i| ((i * 7919) % 101) as f32 / 101.0).collect();
        let packed: Vec<Px4> = src.iter().map(|&v| [v, 1.0 - v, v * v, 0.5]).collect();
        for r in [0, 1, 3, 12, 40] {
            let mut got = vec![[0.0; 4]; w * h];
            BoxFilter::new(w, h, r).mean(&packed, &mut got);
            for (k, f) in [|v: f32| v, |v: f32| 1.0 - v, |v: f32| v * v, |_: f32| 0.5].into_iter().enumerate()
            {
                let plane: Vec<f32> = src.iter().map(|&v| f(v)).collect();
                let want = brute_mean(&plane, w, h, r);
                for (a, b) in got.iter().zip(&want) {
                    assert!((a[k] - b).abs() < 2e-6, "r {r} plane {k}: {} vs {b}", a[k]);
                }
            }
        }
    }

    /// A two-colour image whose true boundary is a vertical edge at x = 20, and probabilities that blur it
    /// 2 pixels to the right: the filter puts the decision back on the colour edge.
    #[test]
    fn probabilities_snap_to_the_colour_edge_and_still_sum_to_one() {
        let (w, h, c) = (48, 20, 3);
        let n = w * h;
        let colour = |x: usize| if x < 20 { [0.8f32, 0.2, 0.1] } else { [0.1, 0.3, 0.7] };
        let guide: Vec<Vec<f32>> = (0..3).map(|k| (0..n).map(|i| colour(i % w)[k]).collect()).collect();
        let mut probs = vec![0.0f32; c * n];
        for i in 0..n {
            // Class 1 left of x = 22 (2 pixels off the edge), softly; class 2 the rest; class 0 a little.
            let t = 1.0 / (1.0 + (((i % w) as f32 - 22.0) / 2.0).exp());
            probs[n + i] = 0.9 * t;
            probs[2 * n + i] = 0.9 * (1.0 - t);
            probs[i] = 0.1;
        }
        let before = |x: usize, p: &[f32]| p[n + 5 * w + x] > p[2 * n + 5 * w + x];
        assert!(before(21, &probs), "the blurred input labels x = 21 as class 1");
        GuidedFilter::new(w, h, GuidedRefine { radius: 6, eps: 1e-4, subsample: 1 }).apply(
            [&guide[0], &guide[1], &guide[2]],
            &mut probs,
            c,
        );
        for x in 0..w {
            assert_eq!(before(x, &probs), x < 20, "x = {x}");
        }
        for i in 0..n {
            let s: f32 = (0..c).map(|k| probs[k * n + i]).sum();
            assert!((s - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn reduce_is_the_block_mean() {
        let (w, h) = (12, 6);
        let src: Vec<f32> = (0..w * h).map(|i| ((i * 31) % 17) as f32 / 17.0).collect();
        for s in [1, 2, 3] {
            let (wl, hl) = (w / s, h / s);
            let mut out = vec![0.0; wl * hl];
            reduce(&src, w, s, &mut out);
            for y in 0..hl {
                for x in 0..wl {
                    let mut m = 0.0;
                    for dy in 0..s {
                        for dx in 0..s {
                            m += src[(y * s + dy) * w + x * s + dx];
                        }
                    }
                    let m = m / (s * s) as f32;
                    assert!((out[y * wl + x] - m).abs() < 1e-6, "s {s} ({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn refinement_names_parse() {
        assert_eq!("none".parse::<Refinement>(), Ok(Refinement::None));
        assert_eq!("guided".parse::<Refinement>(), Ok(Refinement::default()));
        assert_eq!(
            "guided:4:1e-3".parse::<Refinement>(),
            Ok(Refinement::Guided(GuidedRefine { radius: 4, eps: 1e-3, subsample: 2 }))
        );
        for bad in ["guided:4", "guided:x:1", "guided:4:0", "crf"] {
            assert!(bad.parse::<Refinement>().is_err(), "{bad}");
        }
    }

    #[test]
    fn fast_exp_matches_libm() {
        let mut worst = 0.0f32;
        for i in 0..=200_000 {
            let x = -(i as f32) * 87.0 / 200_000.0;
            let (a, b) = (exp_nonpositive(x), x.exp());
            worst = worst.max(((a - b) / b).abs());
        }
        assert!(worst < 2e-5, "relative error {worst}");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-100.0), 0.0);
        assert_eq!(exp_nonpositive(f32::NEG_INFINITY), 0.0);
    }

    #[test]
    fn softmax_normalises_each_pixel() {
        let mut l = vec![1.0, -2.0, 0.5, 3.0, 0.0, 0.0];
        softmax_planes(&mut l, 3, 2);
        assert!((l[0] + l[2] + l[4] - 1.0).abs() < 1e-6 && (l[1] + l[3] + l[5] - 1.0).abs() < 1e-6);
        assert!(l[0] > l[2] && l[3] > l[1]);
    }
}
