//! Frame to network input, exactly as `training/segtrain/data.py` does it: reduce the 8-bit sRGB image by an
//! integer box mean (round half up) to the model size, then `x = (v / 255 - mean[c]) / std[c]` in float32,
//! RGB channel order, NCHW layout.

use image::RgbImage;

use super::{ModelSpec, SegmentationError};

/// The integer factor between a `width x height` frame and the model input, if there is one.
pub fn reduction_factor(width: u32, height: u32, spec: &ModelSpec) -> Result<u32, SegmentationError> {
    let err = || SegmentationError::ImageSize { width, height, in_w: spec.width, in_h: spec.height };
    if width == 0 || !width.is_multiple_of(spec.width) || !height.is_multiple_of(spec.height) {
        return Err(err());
    }
    let f = width / spec.width;
    if height / spec.height != f {
        return Err(err());
    }
    Ok(f)
}

/// The network input (`[1, 3, H, W]` float32, row-major) for `rgb`, and the reduction factor used.
///
/// # Errors
/// [`SegmentationError::ImageSize`] unless the image is the model size times an integer.
pub fn network_input(rgb: &RgbImage, spec: &ModelSpec) -> Result<(Vec<f32>, u32), SegmentationError> {
    let f = reduction_factor(rgb.width(), rgb.height(), spec)?;
    let (w, h) = (spec.width as usize, spec.height as usize);
    let n = f * f;
    let src = rgb.as_raw();
    let sw = rgb.width() as usize;
    let mut out = vec![0.0f32; 3 * w * h];
    let (plane_r, rest) = out.split_at_mut(w * h);
    let (plane_g, plane_b) = rest.split_at_mut(w * h);
    let scale = |v: u32, c: usize| (v as f32 / 255.0f32 - spec.mean[c]) / spec.std[c];
    for y in 0..h {
        for x in 0..w {
            let mut s = [0u32; 3];
            for dy in 0..f as usize {
                let row = (y * f as usize + dy) * sw;
                for dx in 0..f as usize {
                    let p = (row + x * f as usize + dx) * 3;
                    s[0] += src[p] as u32;
                    s[1] += src[p + 1] as u32;
                    s[2] += src[p + 2] as u32;
                }
            }
            let v = s.map(|t| (t + n / 2) / n);
            let i = y * w + x;
            plane_r[i] = scale(v[0], 0);
            plane_g[i] = scale(v[1], 1);
            plane_b[i] = scale(v[2], 2);
        }
    }
    Ok((out, f))
}
