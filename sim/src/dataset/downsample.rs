//! Integer-factor image reduction: box mean for RGB, majority vote for labels. The segmenter's
//! pre-processing reduces 640x480 frames the same way, so the network sees the same kind of image.

use image::{GrayImage, RgbImage};
use thiserror::Error;

/// An image size that is not an integer reduction of the source.
#[derive(Debug, Error, PartialEq, Eq)]
#[error(
    "cannot reduce {src_w}x{src_h} to {dst_w}x{dst_h}: the size must divide the source by one integer factor"
)]
pub struct DownsampleError {
    /// Source width, pixels.
    pub src_w: u32,
    /// Source height, pixels.
    pub src_h: u32,
    /// Requested width, pixels.
    pub dst_w: u32,
    /// Requested height, pixels.
    pub dst_h: u32,
}

fn factor(src: (u32, u32), dst: (u32, u32)) -> Result<u32, DownsampleError> {
    let err = DownsampleError { src_w: src.0, src_h: src.1, dst_w: dst.0, dst_h: dst.1 };
    if dst.0 == 0
        || dst.1 == 0
        || !src.0.is_multiple_of(dst.0)
        || !src.1.is_multiple_of(dst.1)
        || src.0 / dst.0 != src.1 / dst.1
    {
        return Err(err);
    }
    Ok(src.0 / dst.0)
}

/// Mean of each `f x f` block (f = source / destination size), rounded half up:
/// `out = (sum + f²/2) / f²` in integers.
///
/// # Errors
/// [`DownsampleError`] when the sizes are not related by one integer factor.
pub fn box_mean_rgb(img: &RgbImage, width: u32, height: u32) -> Result<RgbImage, DownsampleError> {
    let f = factor(img.dimensions(), (width, height))?;
    if f == 1 {
        return Ok(img.clone());
    }
    let n = f * f;
    Ok(RgbImage::from_fn(width, height, |x, y| {
        let mut s = [0u32; 3];
        for dy in 0..f {
            for dx in 0..f {
                let p = img.get_pixel(x * f + dx, y * f + dy).0;
                for c in 0..3 {
                    s[c] += p[c] as u32;
                }
            }
        }
        image::Rgb(s.map(|v| ((v + n / 2) / n) as u8))
    }))
}

/// The most frequent label of each `f x f` block; ties go to the label that reaches the top count first
/// in raster order.
///
/// # Errors
/// [`DownsampleError`] when the sizes are not related by one integer factor.
pub fn majority_labels(labels: &GrayImage, width: u32, height: u32) -> Result<GrayImage, DownsampleError> {
    let f = factor(labels.dimensions(), (width, height))?;
    if f == 1 {
        return Ok(labels.clone());
    }
    Ok(GrayImage::from_fn(width, height, |x, y| {
        let mut counts = [0u16; 256];
        let mut best = (0u16, 0u8);
        for dy in 0..f {
            for dx in 0..f {
                let l = labels.get_pixel(x * f + dx, y * f + dy).0[0];
                counts[l as usize] += 1;
                if counts[l as usize] > best.0 {
                    best = (counts[l as usize], l);
                }
            }
        }
        image::Luma([best.1])
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_mean_and_majority_on_a_known_block() {
        let img = RgbImage::from_fn(4, 2, |x, _| image::Rgb([x as u8 * 10, 255, 1 + (x % 2) as u8]));
        let out = box_mean_rgb(&img, 2, 1).unwrap();
        assert_eq!(out.get_pixel(0, 0).0, [5, 255, 2]); // (0+10+0+10)/4 = 5; (1+2+1+2)/4 = 1.5 -> 2
        assert_eq!(out.get_pixel(1, 0).0, [25, 255, 2]);
        let labels = GrayImage::from_raw(4, 2, vec![1, 2, 3, 3, 2, 2, 4, 5]).unwrap();
        let out = majority_labels(&labels, 2, 1).unwrap();
        assert_eq!(out.as_raw(), &vec![2, 3]); // 2 wins (3 of 4); 3,3,4,5 -> 3
        let tie = GrayImage::from_raw(2, 2, vec![4, 1, 1, 4]).unwrap();
        assert_eq!(majority_labels(&tie, 1, 1).unwrap().as_raw(), &vec![1]); // 1 reaches 2 votes first
    }

    #[test]
    fn non_integer_factor_is_an_error() {
        let img = RgbImage::new(640, 480);
        assert!(box_mean_rgb(&img, 300, 240).is_err());
        assert!(box_mean_rgb(&img, 320, 160).is_err());
        assert_eq!(box_mean_rgb(&img, 160, 120).unwrap().dimensions(), (160, 120));
    }
}
