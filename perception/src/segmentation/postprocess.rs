//! Network output to labels: per-pixel argmax over the class logits (first maximum wins, as numpy), nearest
//! upsampling back to the frame size, and colour renderings of label images.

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
