//! Pinhole camera with Brown-Conrady lens distortion (OpenCV's model, k1 k2 p1 p2 k3).
//!
//! Conventions: the camera frame is optical (x right, y down, z forward), metres.
//! Pixel coordinates have pixel centres at integer values (OpenCV's convention).

use nalgebra::{Point2, Point3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics of an image of `width` x `height` pixels; focal lengths and principal point in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Focal length along x (px).
    pub fx: f64,
    /// Focal length along y (px).
    pub fy: f64,
    /// Principal point x (px, pixel centres at integers).
    pub cx: f64,
    /// Principal point y (px).
    pub cy: f64,
}

/// Brown-Conrady distortion coefficients (radial k1, k2, k3; tangential p1, p2), OpenCV's ordering and signs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Distortion {
    /// Radial r² coefficient.
    pub k1: f64,
    /// Radial r⁴ coefficient.
    pub k2: f64,
    /// Tangential coefficient p1.
    pub p1: f64,
    /// Tangential coefficient p2.
    pub p2: f64,
    /// Radial r⁶ coefficient (optional, 0 by default).
    #[serde(default)]
    pub k3: f64,
}

impl Distortion {
    /// No distortion.
    pub const NONE: Distortion = Distortion { k1: 0.0, k2: 0.0, p1: 0.0, p2: 0.0, k3: 0.0 };

    /// True when every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        *self == Self::NONE
    }

    /// Applies distortion to an undistorted normalised image point (x/z, y/z).
    pub fn distort(&self, xn: Vector2<f64>) -> Vector2<f64> {
        let (x, y) = (xn.x, xn.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let dx = 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let dy = self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        Vector2::new(x * radial + dx, y * radial + dy)
    }

    /// Inverts [`Distortion::distort`] by Gauss-Newton on the 2x2 Jacobian (converges in a few iterations
    /// for realistic lenses; far more robust than the fixed-point iteration near the image corners).
    pub fn undistort(&self, xd: Vector2<f64>) -> Vector2<f64> {
        if self.is_zero() {
            return xd;
        }
        let mut x = xd;
        for _ in 0..20 {
            let f = self.distort(x) - xd;
            if f.norm_squared() < 1e-24 {
                break;
            }
            let j = self.jacobian(x);
            let step = match j.try_inverse() {
                Some(inv) => inv * f,
                None => f,
            };
            x -= step;
        }
        x
    }

    /// d distort / d xn, a 2x2 matrix.
    pub fn jacobian(&self, xn: Vector2<f64>) -> nalgebra::Matrix2<f64> {
        let (x, y) = (xn.x, xn.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let dradial_dr2 = self.k1 + 2.0 * self.k2 * r2 + 3.0 * self.k3 * r2 * r2;
        let dr2dx = 2.0 * x;
        let dr2dy = 2.0 * y;
        let dxdx = radial + x * dradial_dr2 * dr2dx + 2.0 * self.p1 * y + self.p2 * (dr2dx + 4.0 * x);
        let dxdy = x * dradial_dr2 * dr2dy + 2.0 * self.p1 * x + self.p2 * dr2dy;
        let dydx = y * dradial_dr2 * dr2dx + self.p1 * dr2dx + 2.0 * self.p2 * y;
        let dydy = radial + y * dradial_dr2 * dr2dy + self.p1 * (dr2dy + 4.0 * y) + 2.0 * self.p2 * x;
        nalgebra::Matrix2::new(dxdx, dxdy, dydx, dydy)
    }
}

/// A camera: intrinsics plus distortion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraModel {
    /// Pinhole intrinsics.
    pub intrinsics: Intrinsics,
    /// Lens distortion.
    pub distortion: Distortion,
}

impl CameraModel {
    /// A camera without distortion.
    pub fn pinhole(intrinsics: Intrinsics) -> Self {
        Self { intrinsics, distortion: Distortion::NONE }
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.intrinsics.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.intrinsics.height
    }

    /// Normalised (undistorted) coordinates to pixel coordinates, applying distortion.
    pub fn normalized_to_pixel(&self, xn: Vector2<f64>) -> Point2<f64> {
        let d = self.distortion.distort(xn);
        let k = &self.intrinsics;
        Point2::new(k.fx * d.x + k.cx, k.fy * d.y + k.cy)
    }

    /// Pixel coordinates to undistorted normalised coordinates (x/z, y/z).
    pub fn pixel_to_normalized(&self, px: Point2<f64>) -> Vector2<f64> {
        let k = &self.intrinsics;
        let xd = Vector2::new((px.x - k.cx) / k.fx, (px.y - k.cy) / k.fy);
        self.distortion.undistort(xd)
    }

    /// Projects a point in the camera frame (metres) to pixels; `None` behind or on the camera plane.
    pub fn project(&self, p_camera: &Point3<f64>) -> Option<Point2<f64>> {
        if p_camera.z <= 1e-9 {
            return None;
        }
        Some(self.normalized_to_pixel(Vector2::new(p_camera.x / p_camera.z, p_camera.y / p_camera.z)))
    }

    /// Back-projects a pixel with depth `z` (metres along the optical axis, not along the ray) into the camera frame.
    pub fn unproject(&self, px: Point2<f64>, z: f64) -> Point3<f64> {
        let xn = self.pixel_to_normalized(px);
        Point3::new(xn.x * z, xn.y * z, z)
    }

    /// Unit-length viewing ray through a pixel, in the camera frame.
    pub fn pixel_ray(&self, px: Point2<f64>) -> Vector3<f64> {
        let xn = self.pixel_to_normalized(px);
        Vector3::new(xn.x, xn.y, 1.0).normalize()
    }

    /// True when a pixel position lies inside the image (pixel centres at integers, so the valid range is
    /// [-0.5, width - 0.5)).
    pub fn in_image(&self, px: &Point2<f64>) -> bool {
        px.x >= -0.5
            && px.y >= -0.5
            && px.x < self.intrinsics.width as f64 - 0.5
            && px.y < self.intrinsics.height as f64 - 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinect_ir() -> CameraModel {
        CameraModel {
            intrinsics: Intrinsics {
                width: 640,
                height: 480,
                fx: 582.93,
                fy: 582.27,
                cx: 316.09,
                cy: 244.28,
            },
            distortion: Distortion { k1: -0.12, k2: 0.25, p1: 0.0015, p2: -0.001, k3: -0.05 },
        }
    }

    #[test]
    fn project_unproject_round_trip_over_the_image() {
        let cam = kinect_ir();
        for v in (0..480).step_by(17) {
            for u in (0..640).step_by(23) {
                let px = Point2::new(u as f64, v as f64);
                let p = cam.unproject(px, 1.7);
                let back = cam.project(&p).unwrap();
                assert!((back - px).norm() < 1e-3, "pixel {px:?} came back as {back:?}");
                assert!((p.z - 1.7).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn distortion_jacobian_matches_finite_differences() {
        let d = kinect_ir().distortion;
        let x = Vector2::new(0.31, -0.22);
        let j = d.jacobian(x);
        let h = 1e-7;
        for c in 0..2 {
            let mut e = Vector2::zeros();
            e[c] = h;
            let fd = (d.distort(x + e) - d.distort(x - e)) / (2.0 * h);
            assert!((fd - j.column(c)).norm() < 1e-6);
        }
    }

    #[test]
    fn behind_camera_does_not_project() {
        assert!(kinect_ir().project(&Point3::new(0.0, 0.0, -1.0)).is_none());
    }
}
