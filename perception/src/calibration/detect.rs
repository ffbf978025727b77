//! Sub-pixel ChArUco corner detection with the `calib-targets` crate (ChESS corners + marker decoding +
//! corner refinement), and image loading with errors that name the file.
//!
//! Pixel convention: `calib-targets` reports positions with pixel centres at integer coordinates, the same
//! as [`robots::CameraModel`], so no half-pixel shift is applied (checked against the true projections in
//! the rendered-image tests).

use std::path::Path;

use calib_targets::charuco::CharucoParams;
use calib_targets::detect::detect_charuco;
use image::GrayImage;
use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use super::error::CalibrationError;
use super::target::CharucoTarget;

/// Fewest corners for a view to be used (a homography needs 4; 6 leaves a margin against bad decodes).
pub const MIN_CORNERS_PER_VIEW: usize = 6;

/// One detected corner.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CornerObservation {
    /// ChArUco corner id (see [`CharucoTarget::corner`]).
    pub id: u32,
    /// Position in the image (px, pixel centres at integers).
    pub px: Point2<f64>,
}

/// A reusable detector for one target.
#[derive(Clone, Debug)]
pub struct CornerDetector {
    target: CharucoTarget,
    params: CharucoParams,
}

impl CornerDetector {
    /// Builds the detector of `target` (validates the target).
    pub fn new(target: &CharucoTarget) -> Result<Self, CalibrationError> {
        let spec = target.board_spec()?;
        Ok(Self { target: target.clone(), params: CharucoParams::for_board(spec) })
    }

    /// The target this detector looks for.
    pub fn target(&self) -> &CharucoTarget {
        &self.target
    }

    /// Detects the target's corners in a grey image. `what` labels the image in errors (a file name or a
    /// view label). Errors with [`CalibrationError::NoTarget`] when the board is not found or fewer than
    /// [`MIN_CORNERS_PER_VIEW`] corners are.
    pub fn detect(&self, image: &GrayImage, what: &str) -> Result<Vec<CornerObservation>, CalibrationError> {
        let no = |reason: String| CalibrationError::NoTarget { what: what.to_string(), reason };
        if image.width() < 16 || image.height() < 16 {
            return Err(no(format!("image is only {}x{} px", image.width(), image.height())));
        }
        let det = detect_charuco(image, &self.params).map_err(|e| no(e.to_string()))?;
        let n = self.target.num_corners() as u32;
        let mut out: Vec<CornerObservation> = det
            .corners
            .iter()
            .filter(|c| c.id < n && c.position.x.is_finite() && c.position.y.is_finite())
            .map(|c| CornerObservation {
                id: c.id,
                px: Point2::new(c.position.x as f64, c.position.y as f64),
            })
            .collect();
        out.sort_by_key(|c| c.id);
        out.dedup_by_key(|c| c.id);
        if out.len() < MIN_CORNERS_PER_VIEW {
            return Err(no(format!("only {} corners found (need {MIN_CORNERS_PER_VIEW})", out.len())));
        }
        Ok(out)
    }
}

/// Reads an image file as grey; errors name the file.
pub fn load_gray(path: &Path) -> Result<GrayImage, CalibrationError> {
    let img = image::ImageReader::open(path)
        .map_err(|e| CalibrationError::Image { path: path.to_path_buf(), reason: e.to_string() })?
        .with_guessed_format()
        .map_err(|e| CalibrationError::Image { path: path.to_path_buf(), reason: e.to_string() })?
        .decode()
        .map_err(|e| CalibrationError::Image { path: path.to_path_buf(), reason: e.to_string() })?;
    Ok(img.to_luma8())
}

/// Reads an image file and detects the target in it.
pub fn detect_file(
    detector: &CornerDetector,
    path: &Path,
) -> Result<Vec<CornerObservation>, CalibrationError> {
    let img = load_gray(path)?;
    detector.detect(&img, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blank_image_has_no_target() {
        let d = CornerDetector::new(&CharucoTarget::default()).unwrap();
        let img = GrayImage::from_pixel(640, 480, image::Luma([128]));
        let err = d.detect(&img, "blank").unwrap_err();
        assert!(matches!(err, CalibrationError::NoTarget { .. }), "{err}");
        assert!(err.to_string().contains("blank"));
    }

    #[test]
    fn corrupt_file_error_names_the_file() {
        let dir = std::env::temp_dir().join(format!("calib_corrupt_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("broken.png");
        std::fs::write(&path, b"\x89PNG\r\n\x1a\nnot really a png").unwrap();
        let err = load_gray(&path).unwrap_err();
        assert!(err.to_string().contains("broken.png"), "{err}");
        let err = load_gray(&dir.join("missing.png")).unwrap_err();
        assert!(err.to_string().contains("missing.png"), "{err}");
    }

    #[test]
    fn the_flat_plate_image_is_detected_exactly() {
        let t = CharucoTarget::default();
        let d = CornerDetector::new(&t).unwrap();
        // The plate texture itself seen head-on: 40 px per square, 20 px margin; corner (i, j) squares from
        // the pattern origin is at texel boundary 20 + 40 i, i.e. pixel coordinate 20 + 40 i - 0.5.
        // A little optical blur: ChESS needs a grey-level saddle, not a binary step on the pixel grid.
        let img = image::imageops::blur(&t.plate_image(40).unwrap(), 1.0);
        let corners = d.detect(&img, "plate").unwrap();
        assert!(corners.len() >= 30, "found {}", corners.len());
        for c in &corners {
            let p = t.corner(c.id).unwrap();
            let expect =
                Point2::new(20.0 + p.x / t.square_m * 40.0 - 0.5, 20.0 + p.y / t.square_m * 40.0 - 0.5);
            assert!((c.px - expect).norm() < 0.3, "corner {} at {} expected {}", c.id, c.px, expect);
        }
    }
}
