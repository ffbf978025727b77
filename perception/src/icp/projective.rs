//! Projective data association for a target seen from one camera (a ray-cast model candidate, a depth image):
//! a source point's correspondence is looked up where it projects into that camera's image, O(1) per query,
//! instead of searched for in the kd-tree.

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::IcpError;

/// A pinhole camera that sees the target, for projective association: its pose in the target frame (optical
/// convention: x right, y down, z forward) and intrinsics, no distortion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProjectiveView {
    /// Pose of the camera in the target frame: `p_target = t_target_view * p_view`.
    pub t_target_view: Isometry3<f64>,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length, pixels (square pixels).
    pub focal_px: f64,
    /// Principal point x, pixels.
    pub cx_px: f64,
    /// Principal point y, pixels.
    pub cy_px: f64,
}

/// Half-width of the pixel window searched about a query's projection (3x3 pixels): covers the holes between
/// the projected points of a target sampled at about one point per pixel, and the rounding of the projection.
const WINDOW: i64 = 1;

/// Largest image side accepted (pixels): the index is one `u32` per pixel.
const MAX_SIDE: u32 = 8192;

/// The target's points projected into a [`ProjectiveView`]: per pixel, the point nearest to the camera.
/// Built by [`super::IcpTarget::with_view`].
pub(crate) struct ProjectiveIndex {
    /// `t_view_target` as a rotation matrix and a translation (cheaper to apply than the quaternion).
    r_view_target: Matrix3<f64>,
    p_view_target: Vector3<f64>,
    focal_px: f64,
    cx_px: f64,
    cy_px: f64,
    width: usize,
    height: usize,
    /// Per pixel (row-major), the key of the front-most target point projecting there; `u32::MAX`: none.
    /// (Copies of the points' coordinates beside the keys measured no faster, at 7x the memory.)
    cells: Vec<u32>,
}

impl ProjectiveIndex {
    /// Indexes `points`, (key, target-frame coordinates) pairs, at the pixels of `view` they project to.
    ///
    /// # Errors
    /// [`IcpError::InvalidParameter`] for an empty, too large or non-finite view.
    pub(crate) fn new(
        view: &ProjectiveView,
        points: impl Iterator<Item = (u32, [f64; 3])>,
    ) -> Result<Self, IcpError> {
        let bad = |name, value: f64, why| Err(IcpError::InvalidParameter { name, value, why });
        if view.width == 0 || view.height == 0 || view.width > MAX_SIDE || view.height > MAX_SIDE {
            return bad(
                "projective view size",
                view.width.max(view.height) as f64,
                "width and height must be 1..=8192 pixels",
            );
        }
        if !(view.focal_px > 0.0 && view.focal_px.is_finite()) {
            return bad("projective view focal_px", view.focal_px, "must be positive and finite");
        }
        if !(view.cx_px.is_finite() && view.cy_px.is_finite()) {
            return bad("projective view principal point", view.cx_px + view.cy_px, "must be finite");
        }
        let pose = view.t_target_view.to_homogeneous();
        if !pose.iter().all(|v| v.is_finite()) {
            return bad("projective view pose", f64::NAN, "must be finite");
        }
        let (width, height) = (view.width as usize, view.height as usize);
        let t_view_target = view.t_target_view.inverse();
        let mut index = Self {
            r_view_target: t_view_target.rotation.to_rotation_matrix().into_inner(),
            p_view_target: t_view_target.translation.vector,
            focal_px: view.focal_px,
            cx_px: view.cx_px,
            cy_px: view.cy_px,
            width,
            height,
            cells: vec![u32::MAX; width * height],
        };
        let mut depth = vec![f64::INFINITY; width * height];
        for (key, [x, y, z]) in points {
            let q = index.to_view(&Point3::new(x, y, z));
            if let Some(k) = index.pixel(&q) {
                // The front-most point: what the camera saw there (ties: the first given).
                if q.z < depth[k] {
                    depth[k] = q.z;
                    index.cells[k] = key;
                }
            }
        }
        Ok(index)
    }

    /// A target-frame point in the view frame.
    #[inline(always)]
    fn to_view(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.r_view_target * p.coords + self.p_view_target)
    }

    /// The pixel (row-major index) of a point in the view frame, `None` behind the camera or outside the image.
    #[inline]
    fn pixel(&self, q: &Point3<f64>) -> Option<usize> {
        let (u, v) = self.project(q)?;
        (u >= 0 && v >= 0 && (u as usize) < self.width && (v as usize) < self.height)
            .then(|| v as usize * self.width + u as usize)
    }

    /// Rounded pixel coordinates of a point in the view frame, `None` behind the camera.
    #[inline]
    fn project(&self, q: &Point3<f64>) -> Option<(i64, i64)> {
        // NaN compares false: no pixel either.
        if q.z.is_nan() || q.z <= 1e-9 {
            return None;
        }
        let inv_z = 1.0 / q.z;
        let u = self.focal_px * q.x * inv_z + self.cx_px;
        let v = self.focal_px * q.y * inv_z + self.cy_px;
        // Left of or above the image by more than a pixel, or far outside: no pixel (also keeps the casts below
        // in range).
        if !(u > -1.5 && u < 1e6 && v > -1.5 && v < 1e6) {
            return None;
        }
        // Rounded to the nearest pixel: trunc(x + 1.5) - 1 = floor(x + 0.5) for x > -1.5, without the libm call
        // `f64::round` becomes on baseline x86-64.
        Some(((u + 1.5) as i64 - 1, (v + 1.5) as i64 - 1))
    }

    /// Among the indexed points in the 3x3 pixels about where `p` (target frame) projects, the one nearest to
    /// `p` within `sqrt(max_d2)`: its key, coordinates and squared distance; `point(key)` gives a key's
    /// coordinates. Not the nearest target point in general (only the front surface near the ray is looked
    /// at): for coarse passes.
    #[inline]
    pub(crate) fn nearest_within(
        &self,
        p: &Point3<f64>,
        max_d2: f64,
        point: impl Fn(u32) -> [f64; 3],
    ) -> Option<(u32, [f64; 3], f64)> {
        let (u, v) = self.project(&self.to_view(p))?;
        let (w, h) = (self.width as i64, self.height as i64);
        let (x0, x1) = ((u - WINDOW).max(0), (u + WINDOW).min(w - 1));
        if x0 > x1 {
            // Right of the image by more than the window.
            return None;
        }
        let mut best: Option<(u32, [f64; 3], f64)> = None;
        let mut bd = max_d2;
        for y in (v - WINDOW).max(0)..=(v + WINDOW).min(h - 1) {
            let row = (y * w) as usize;
            for &key in &self.cells[row + x0 as usize..=row + x1 as usize] {
                if key == u32::MAX {
                    continue;
                }
                let q = point(key);
                let d2 = (q[0] - p.x).powi(2) + (q[1] - p.y).powi(2) + (q[2] - p.z).powi(2);
                // Strictly closer than the best so far (the first of equals wins), within the gate.
                if d2 <= bd && best.is_none_or(|(_, _, b)| d2 < b) {
                    bd = d2;
                    best = Some((key, q, d2));
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view() -> ProjectiveView {
        // Looking along +z from 1 m behind the origin.
        ProjectiveView {
            t_target_view: Isometry3::translation(0.0, 0.0, -1.0),
            width: 100,
            height: 80,
            focal_px: 100.0,
            cx_px: 50.0,
            cy_px: 40.0,
        }
    }

    #[test]
    fn points_are_found_about_where_they_project_and_the_front_one_wins() {
        // A 1 cm grid on the plane z = 0 (one point per pixel) and, behind it, a copy at z = 0.1 the camera
        // cannot see.
        let mut pts = Vec::new();
        for i in 0..50 {
            for j in 0..40 {
                let (x, y) = (i as f64 * 0.01 - 0.25, j as f64 * 0.01 - 0.2);
                pts.push([x, y, 0.1]);
                pts.push([x, y, 0.0]);
            }
        }
        let index =
            ProjectiveIndex::new(&view(), pts.iter().enumerate().map(|(k, p)| (k as u32, *p))).unwrap();
        let point = |k: u32| pts[k as usize];
        for (k, p) in pts.iter().enumerate().filter(|(_, p)| p[2] == 0.0).step_by(37) {
            let (key, q, d2) = index.nearest_within(&Point3::new(p[0], p[1], p[2]), 1e-4, point).unwrap();
            assert_eq!((key as usize, q, d2), (k, *p, 0.0));
        }
        // A point just in front of the plane pairs with the plane, not the hidden copy; beyond the gate, nothing.
        let (key, _, d2) = index.nearest_within(&Point3::new(0.0, 0.0, 0.095), 0.01, point).unwrap();
        assert_eq!(pts[key as usize][2], 0.0);
        assert!((d2 - 0.095f64.powi(2)).abs() < 1e-12);
        assert!(index.nearest_within(&Point3::new(0.0, 0.0, 0.05), 1e-4, point).is_none());
        // Behind the camera or outside the image: nothing.
        assert!(index.nearest_within(&Point3::new(0.0, 0.0, -1.5), f64::INFINITY, point).is_none());
        assert!(index.nearest_within(&Point3::new(5.0, 0.0, 0.0), f64::INFINITY, point).is_none());
    }

    #[test]
    fn bad_views_are_clear_errors() {
        let none = std::iter::empty();
        for v in [
            ProjectiveView { width: 0, ..view() },
            ProjectiveView { height: 9000, ..view() },
            ProjectiveView { focal_px: -1.0, ..view() },
            ProjectiveView { cx_px: f64::NAN, ..view() },
        ] {
            let e = ProjectiveIndex::new(&v, none.clone()).err().expect("an error");
            assert!(matches!(e, IcpError::InvalidParameter { .. }), "{e}");
        }
    }
}
