//! PNG loading with errors that name the file.

use std::path::Path;

use image::{DynamicImage, GrayImage, RgbImage};
use robots::sensor::DepthImage;

use crate::fusion::error::FusionError;

fn load(path: &Path) -> Result<DynamicImage, FusionError> {
    let reader = image::ImageReader::open(path).map_err(FusionError::io(path))?;
    reader
        .with_guessed_format()
        .map_err(FusionError::io(path))?
        .decode()
        .map_err(|e| FusionError::Image { path: path.to_path_buf(), message: e.to_string() })
}

/// A 16-bit greyscale depth PNG.
pub fn load_depth(path: &Path) -> Result<DepthImage, FusionError> {
    match load(path)? {
        DynamicImage::ImageLuma16(img) => Ok(img),
        other => Err(FusionError::Image {
            path: path.to_path_buf(),
            message: format!("expected a 16-bit greyscale depth PNG, found {:?}", other.color()),
        }),
    }
}

/// An 8-bit RGB PNG (RGBA and grey are converted).
pub fn load_rgb(path: &Path) -> Result<RgbImage, FusionError> {
    Ok(load(path)?.into_rgb8())
}

/// An 8-bit greyscale label PNG.
#[allow(dead_code)]
pub fn load_labels(path: &Path) -> Result<GrayImage, FusionError> {
    match load(path)? {
        DynamicImage::ImageLuma8(img) => Ok(img),
        other => Err(FusionError::Image {
            path: path.to_path_buf(),
            message: format!("expected an 8-bit greyscale label PNG, found {:?}", other.color()),
        }),
    }
}
