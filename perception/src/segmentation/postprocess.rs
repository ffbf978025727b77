//! Network output to labels: per-pixel argmax over the class logits (first maximum wins, as numpy), nearest
//! or bilinear (logits interpolated, then argmax) upsampling back to the frame size, and colour renderings of
//! label images.

use image::{GrayImage, RgbImage};

/// Display colour of each class id (background, engine, funnel, oil bottle, cap, robot); others grey.
pub const PALETTE: [[u8; 3]; 6] =
    [[0, 0, 0], [230, 25, 75], [60, 180, 75], [0, 130, 200], [255, 225, 25], [145, 30, 180]];

/// Argmax over `c` channel planes of `logits` (`[1, c, h, w]` row-major), as a `w x h` label image.
pub fn argmax_labels(logits: &[f32], c: usize, w: u32, h: u32) -> GrayImage {
    let plane = (w * h) as usize;
    debug_assert_eq!(logits.len(), c * plane);
    let mut best = vec![0u8; plane];
    let mut best_v: Vec<f32> = logits[..plane].to_vec();
    for k in 1..c {
        let p = &logits[k * plane..(k + 1) * plane];
        for i in 0..plane {
            if p[i] > best_v[i] {
                best_v[i] = p[i];
                best[i] = k as u8;
            }
        }
    }
    GrayImage::from_raw(w, h, best).expect("sized from w and h")
}

/// Nearest upsampling by an integer factor: output pixel (x, y) takes input pixel (x / f, y / f).
pub fn upsample_labels(labels: &GrayImage, factor: u32) -> GrayImage {
    if factor == 1 {
        return labels.clone();
    }
    GrayImage::from_fn(labels.width() * factor, labels.height() * factor, |x, y| {
        *labels.get_pixel(x / factor, y / factor)
    })
}

/// How network-size outputs become frame-size labels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Upsampling {
    /// Each frame pixel takes the label of the network pixel it falls in ([`upsample_labels`]).
    Nearest,
    /// Each frame pixel takes the argmax of the logits interpolated bilinearly between the four nearest network
    /// pixel centres ([`upsample_logits_argmax`]): boundaries follow the logits' zero crossings at frame
    /// resolution instead of a staircase of `factor`-sized blocks.
    #[default]
    Bilinear,
}

impl Upsampling {
    /// Every variant (the names `dsr segment --upsample` accepts).
    pub const ALL: [Upsampling; 2] = [Self::Bilinear, Self::Nearest];

    /// `nearest` or `bilinear`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Nearest => "nearest",
            Self::Bilinear => "bilinear",
        }
    }
}

impl std::str::FromStr for Upsampling {
    type Err = String;

    /// The variant whose [`Upsampling::name`] is `s`.
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|u| u.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|u| u.name()).collect();
            format!("unknown upsampling `{s}` (expected one of: {})", names.join(", "))
        })
    }
}

/// Source taps of one output coordinate for bilinear upsampling by `factor` with pixel centres aligned
/// (`align_corners = false`): output centre `(o + 0.5) / factor - 0.5` in input pixels, clamped to the
/// image: `(i0, i1, weight of i1)`.
pub(crate) fn taps(o: u32, factor: u32, n: u32) -> (usize, usize, f32) {
    let u = ((o as f32 + 0.5) / factor as f32 - 0.5).clamp(0.0, (n - 1) as f32);
    let i0 = u.floor() as u32;
    let i1 = (i0 + 1).min(n - 1);
    (i0 as usize, i1 as usize, u - i0 as f32)
}

/// Labels of a `(w·factor) x (h·factor)` frame from `[1, c, h, w]` row-major logits: at every frame pixel the
/// argmax (first maximum) of the logits interpolated bilinearly from the four nearest network pixels.
///
/// Where those four pixels share one argmax the interpolated argmax is that class too (a convex combination
/// keeps every inequality `l_k <= l_best`, and the strict ones of the earlier classes), so only pixels on a
/// network-resolution boundary interpolate; the result is exactly the dense computation's.
pub fn upsample_logits_argmax(logits: &[f32], c: usize, w: u32, h: u32, factor: u32) -> GrayImage {
    let small = argmax_labels(logits, c, w, h);
    if factor == 1 {
        return small;
    }
    let plane = (w * h) as usize;
    let lab = small.as_raw();
    let (ow, oh) = (w * factor, h * factor);
    let xt: Vec<(usize, usize, f32)> = (0..ow).map(|x| taps(x, factor, w)).collect();
    let mut out = vec![0u8; (ow * oh) as usize];
    for (y, row) in out.chunks_exact_mut(ow as usize).enumerate() {
        let (y0, y1, fy) = taps(y as u32, factor, h);
        let (r0, r1) = (y0 * w as usize, y1 * w as usize);
        for (o, &(x0, x1, fx)) in row.iter_mut().zip(&xt) {
            let (a, b, cc, d) = (r0 + x0, r0 + x1, r1 + x0, r1 + x1);
            let l = lab[a];
            if lab[b] == l && lab[cc] == l && lab[d] == l {
                *o = l;
                continue;
            }
            let (wa, wb, wc, wd) = ((1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy);
            let mut best = 0u8;
            let mut best_v = f32::NEG_INFINITY;
            for k in 0..c {
                let p = &logits[k * plane..(k + 1) * plane];
                let v = wa * p[a] + wb * p[b] + wc * p[cc] + wd * p[d];
                if v > best_v {
                    best_v = v;
                    best = k as u8;
                }
            }
            *o = best;
        }
    }
    GrayImage::from_raw(ow, oh, out).expect("sized from w, h and factor")
}

fn color(id: u8) -> [u8; 3] {
    PALETTE.get(id as usize).copied().unwrap_or([128, 128, 128])
}

/// The label image in the [`PALETTE`] colours.
pub fn colorize(labels: &GrayImage) -> RgbImage {
    RgbImage::from_fn(labels.width(), labels.height(), |x, y| image::Rgb(color(labels.get_pixel(x, y).0[0])))
}

/// `rgb` with every non-background pixel blended towards its class colour by `alpha` (0..1).
pub fn overlay(rgb: &RgbImage, labels: &GrayImage, alpha: f32) -> RgbImage {
    RgbImage::from_fn(rgb.width(), rgb.height(), |x, y| {
        let p = rgb.get_pixel(x, y).0;
        let l = labels.get_pixel(x.min(labels.width() - 1), y.min(labels.height() - 1)).0[0];
        if l == 0 {
            return image::Rgb(p);
        }
        let c = color(l);
        image::Rgb([0, 1, 2].map(|i| (p[i] as f32 * (1.0 - alpha) + c[i] as f32 * alpha).round() as u8))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Logits of `c` classes on a `w x h` grid from a function of (class, x, y).
    fn grid(c: usize, w: u32, h: u32, f: impl Fn(usize, u32, u32) -> f32) -> Vec<f32> {
        (0..c)
            .flat_map(|k| (0..h).flat_map(move |y| (0..w).map(move |x| (k, x, y))))
            .map(|(k, x, y)| f(k, x, y))
            .collect()
    }

    /// The dense definition: every output pixel interpolates all classes.
    fn dense(logits: &[f32], c: usize, w: u32, h: u32, factor: u32) -> GrayImage {
        let plane = (w * h) as usize;
        GrayImage::from_fn(w * factor, h * factor, |x, y| {
            let (x0, x1, fx) = taps(x, factor, w);
            let (y0, y1, fy) = taps(y, factor, h);
            let at = |k: usize, xx: usize, yy: usize| logits[k * plane + yy * w as usize + xx];
            let mut best = (0u8, f32::NEG_INFINITY);
            for k in 0..c {
                let v = (1.0 - fx) * (1.0 - fy) * at(k, x0, y0)
                    + fx * (1.0 - fy) * at(k, x1, y0)
                    + (1.0 - fx) * fy * at(k, x0, y1)
                    + fx * fy * at(k, x1, y1);
                if v > best.1 {
                    best = (k as u8, v);
                }
            }
            image::Luma([best.0])
        })
    }

    #[test]
    fn bilinear_upsampling_equals_the_dense_interpolation() {
        // Pseudo-random logits with structure (smooth ramps plus a hash), three factors.
        let (c, w, h) = (6, 23, 17);
        let logits = grid(c, w, h, |k, x, y| {
            let hsh = ((x * 73856093) ^ (y * 19349663) ^ (k as u32 * 83492791)) % 1000;
            (k as f32 * 0.3 - 0.05 * x as f32).sin() + 0.2 * y as f32 * (k % 2) as f32 + hsh as f32 * 1e-3
        });
        for factor in [1, 2, 3] {
            assert_eq!(
                upsample_logits_argmax(&logits, c, w, h, factor),
                dense(&logits, c, w, h, factor),
                "x{factor}"
            );
        }
    }

    #[test]
    fn upsampling_names_parse_back_and_others_are_refused() {
        for u in Upsampling::ALL {
            assert_eq!(u.name().parse::<Upsampling>(), Ok(u));
        }
        let err = "cubic".parse::<Upsampling>().unwrap_err();
        assert!(err.contains("cubic") && err.contains("bilinear, nearest"), "{err}");
    }

    #[test]
    fn a_straight_boundary_moves_to_its_zero_crossing() {
        // Two classes whose logits cross at network x = t. Frame pixel X has its centre at network
        // u = (X + 0.5) / 2 - 0.5, so bilinear switches at the first X with u > t; nearest always switches at a
        // block edge (frame x = 10 here, network pixel 5).
        let (w, h) = (10, 4);
        for (t, want) in [(4.1, 9), (4.6, 10), (4.9, 11)] {
            let logits = grid(2, w, h, |k, x, _| if k == 0 { 0.0 } else { x as f32 - t });
            let up = upsample_logits_argmax(&logits, 2, w, h, 2);
            let near = upsample_labels(&argmax_labels(&logits, 2, w, h), 2);
            for y in 0..2 * h {
                assert_eq!((0..20).position(|x| up.get_pixel(x, y).0[0] == 1), Some(want), "t {t}");
                assert_eq!((0..20).position(|x| near.get_pixel(x, y).0[0] == 1), Some(10), "t {t}");
            }
        }
    }
}
