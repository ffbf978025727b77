//! The calibration target: a ChArUco board (OpenCV's modern layout, DICT_4X4_50 by default) printed on a
//! rigid plate with a white margin, and its corner model.
//!
//! Target frame: origin at the top-left corner of the chessboard pattern (not of the plate), x along the
//! columns (right when the printed face is seen upright), y along the rows (down), z into the plate (away
//! from the printed face), metres. ChArUco corner `id` is the row-major index over the inner corners, as in
//! OpenCV and `calib-targets`: corner `id` sits at `((id % (cols-1)) + 1, (id / (cols-1)) + 1)` squares.

use calib_targets::aruco::resolve_dictionary;
use calib_targets::charuco::{CharucoBoardSpec, MarkerLayout};
use calib_targets::printable::{board_primitives, CharucoTargetSpec, Fill, Primitive, TargetSpec};
use image::{GrayImage, Luma};
use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::error::CalibrationError;

/// A ChArUco calibration board.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CharucoTarget {
    /// Squares along x (columns).
    pub cols: u32,
    /// Squares along y (rows).
    pub rows: u32,
    /// Side of one square (m).
    pub square_m: f64,
    /// Marker side as a fraction of the square side, in (0, 1).
    pub marker_rel: f64,
    /// ArUco dictionary name as OpenCV spells it (e.g. `DICT_4X4_50`).
    pub dictionary: String,
    /// White margin around the pattern on the plate (m).
    pub margin_m: f64,
}

impl Default for CharucoTarget {
    /// 8 x 6 squares of 50 mm (35 inner corners, 24 markers), 0.75 markers, DICT_4X4_50, 25 mm margin: a
    /// 0.45 x 0.35 m plate, large enough that the markers stay decodable at 1.5 m from a Kinect1.
    fn default() -> Self {
        Self {
            cols: 8,
            rows: 6,
            square_m: 0.05,
            marker_rel: 0.75,
            dictionary: "DICT_4X4_50".into(),
            margin_m: 0.025,
        }
    }
}

impl CharucoTarget {
    /// Checks the specification (counts, sizes, dictionary large enough).
    pub fn validate(&self) -> Result<(), CalibrationError> {
        if self.cols < 3 || self.rows < 3 {
            return Err(CalibrationError::InvalidTarget(format!(
                "need at least 3 x 3 squares, got {} x {}",
                self.cols, self.rows
            )));
        }
        if !(self.square_m.is_finite() && self.square_m > 0.0) {
            return Err(CalibrationError::InvalidTarget(format!(
                "square_m must be > 0, got {}",
                self.square_m
            )));
        }
        if !(self.marker_rel > 0.0 && self.marker_rel < 1.0) {
            return Err(CalibrationError::InvalidTarget(format!(
                "marker_rel must be in (0, 1), got {}",
                self.marker_rel
            )));
        }
        if !(self.margin_m.is_finite() && self.margin_m >= 0.0) {
            return Err(CalibrationError::InvalidTarget(format!(
                "margin_m must be >= 0, got {}",
                self.margin_m
            )));
        }
        let dict = resolve_dictionary(&self.dictionary).ok_or_else(|| {
            CalibrationError::InvalidTarget(format!("unknown dictionary `{}`", self.dictionary))
        })?;
        let markers = (self.cols * self.rows / 2) as usize;
        if dict.codes().len() < markers {
            return Err(CalibrationError::InvalidTarget(format!(
                "dictionary {} has {} codes, the board needs {markers}",
                self.dictionary,
                dict.codes().len()
            )));
        }
        Ok(())
    }

    /// Number of inner (ChArUco) corners.
    pub fn num_corners(&self) -> usize {
        ((self.cols - 1) * (self.rows - 1)) as usize
    }

    /// Position of ChArUco corner `id` in the target frame (m, z = 0); `None` for an id off the board.
    pub fn corner(&self, id: u32) -> Option<Point3<f64>> {
        let inner_cols = self.cols - 1;
        if id as usize >= self.num_corners() {
            return None;
        }
        let i = (id % inner_cols) as f64 + 1.0;
        let j = (id / inner_cols) as f64 + 1.0;
        Some(Point3::new(i * self.square_m, j * self.square_m, 0.0))
    }

    /// All inner corners in id order (target frame, m).
    pub fn corners(&self) -> Vec<Point3<f64>> {
        (0..self.num_corners() as u32).filter_map(|id| self.corner(id)).collect()
    }

    /// Size of the chessboard pattern (m): (width along x, height along y).
    pub fn pattern_size_m(&self) -> (f64, f64) {
        (self.cols as f64 * self.square_m, self.rows as f64 * self.square_m)
    }

    /// Plate corners (target frame, m) in the order top-left, top-right, bottom-right, bottom-left, with the
    /// margin included.
    pub fn plate_outline(&self) -> [Point3<f64>; 4] {
        let (w, h) = self.pattern_size_m();
        let m = self.margin_m;
        [
            Point3::new(-m, -m, 0.0),
            Point3::new(w + m, -m, 0.0),
            Point3::new(w + m, h + m, 0.0),
            Point3::new(-m, h + m, 0.0),
        ]
    }

    /// The detector's board specification (cell size in metres).
    pub fn board_spec(&self) -> Result<CharucoBoardSpec, CalibrationError> {
        self.validate()?;
        let dict = resolve_dictionary(&self.dictionary).ok_or_else(|| {
            CalibrationError::InvalidTarget(format!("unknown dictionary `{}`", self.dictionary))
        })?;
        Ok(CharucoBoardSpec::new(self.rows, self.cols, self.square_m as f32, self.marker_rel as f32, dict)
            .with_marker_layout(MarkerLayout::OpenCvCharuco))
    }

    /// The printed plate as a grey image, `px_per_square` texels per square, margin included: texel (i, j)
    /// covers target-frame x in `[-margin + i/ppm, -margin + (i+1)/ppm)` (same for y), where
    /// `ppm = px_per_square / square_m`. The pattern is painted from `calib-targets`' own printable
    /// primitives, so it is exactly the board its detector expects.
    pub fn plate_image(&self, px_per_square: u32) -> Result<GrayImage, CalibrationError> {
        self.validate()?;
        let dict = resolve_dictionary(&self.dictionary).ok_or_else(|| {
            CalibrationError::InvalidTarget(format!("unknown dictionary `{}`", self.dictionary))
        })?;
        let spec = TargetSpec::Charuco(CharucoTargetSpec::new(
            self.rows,
            self.cols,
            self.square_m * 1e3,
            self.marker_rel,
            dict,
        ));
        let prims = board_primitives(&spec).map_err(|e| CalibrationError::InvalidTarget(e.to_string()))?;
        let px_per_mm = px_per_square as f64 / (self.square_m * 1e3);
        let margin_px = (self.margin_m * 1e3 * px_per_mm).round() as i64;
        let (w, h) = self.pattern_size_m();
        let width = (w * 1e3 * px_per_mm).round() as i64 + 2 * margin_px;
        let height = (h * 1e3 * px_per_mm).round() as i64 + 2 * margin_px;
        let mut img = GrayImage::from_pixel(width as u32, height as u32, Luma([255]));
        let mut fill_rect = |x_mm: f64, y_mm: f64, w_mm: f64, h_mm: f64, g: u8| {
            // Primitive edges fall on texel boundaries (integer px_per_square, marker bits on whole texels
            // when px_per_square is a multiple of the bit count); round to the nearest boundary.
            let x0 = (x_mm * px_per_mm).round() as i64 + margin_px;
            let y0 = (y_mm * px_per_mm).round() as i64 + margin_px;
            let x1 = ((x_mm + w_mm) * px_per_mm).round() as i64 + margin_px;
            let y1 = ((y_mm + h_mm) * px_per_mm).round() as i64 + margin_px;
            for y in y0.max(0)..y1.min(height) {
                for x in x0.max(0)..x1.min(width) {
                    img.put_pixel(x as u32, y as u32, Luma([g]));
                }
            }
        };
        let grey = |f: &Fill| if matches!(f, Fill::Black) { 0u8 } else { 255u8 };
        for p in &prims {
            match p {
                Primitive::Rect { x_mm, y_mm, width_mm, height_mm, fill } => {
                    fill_rect(*x_mm, *y_mm, *width_mm, *height_mm, grey(fill))
                }
                Primitive::RectWithHole {
                    x_mm,
                    y_mm,
                    width_mm,
                    height_mm,
                    hole_x_mm,
                    hole_y_mm,
                    hole_width_mm,
                    hole_height_mm,
                    fill,
                } => {
                    fill_rect(*x_mm, *y_mm, *width_mm, *height_mm, grey(fill));
                    fill_rect(*hole_x_mm, *hole_y_mm, *hole_width_mm, *hole_height_mm, 255);
                }
                Primitive::Circle { .. } => {
                    return Err(CalibrationError::InvalidTarget(
                        "unexpected circle in a ChArUco board".into(),
                    ))
                }
                _ => return Err(CalibrationError::InvalidTarget("unknown board primitive".into())),
            }
        }
        Ok(img)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_follow_the_row_major_id() {
        let t = CharucoTarget::default();
        assert_eq!(t.num_corners(), 35);
        assert_eq!(t.corner(0).unwrap(), Point3::new(0.05, 0.05, 0.0));
        assert_eq!(t.corner(7).unwrap(), Point3::new(0.05, 0.10, 0.0));
        assert!(t.corner(35).is_none());
    }

    #[test]
    fn plate_image_has_black_top_left_square_inside_the_margin() {
        let t = CharucoTarget::default();
        let img = t.plate_image(60).unwrap();
        assert_eq!(img.dimensions(), (8 * 60 + 60, 6 * 60 + 60));
        assert_eq!(img.get_pixel(5, 5).0[0], 255, "margin is white");
        assert_eq!(img.get_pixel(30 + 10, 30 + 10).0[0], 0, "square (0,0) is black");
    }

    #[test]
    fn bad_specs_are_rejected() {
        let t = CharucoTarget { dictionary: "DICT_NOPE".into(), ..Default::default() };
        assert!(matches!(t.validate(), Err(CalibrationError::InvalidTarget(_))));
        let t = CharucoTarget { cols: 20, rows: 20, ..Default::default() };
        assert!(t.validate().is_err(), "200 markers do not fit DICT_4X4_50");
    }
}
