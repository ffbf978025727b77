//! The depth camera as fusion uses it: f32, a per-pixel table of undistorted rays for back-projection and a
//! distorting projection, with the pixel mapping of every pyramid level.

use nalgebra::Point2;
use robots::CameraModel;

use super::math::Rigid32;
use super::params::PYRAMID_LEVELS;

/// Points per batch of [`FusionCamera::project_lanes`].
pub const LANES: usize = 8;

/// Pinhole parameters of one pyramid level (pixels of that level; used for image-term Jacobians, where the
/// lens distortion's own Jacobian, close to identity, is left out).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelIntrinsics {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Focal lengths, pixels.
    pub fx: f32,
    /// Focal lengths, pixels.
    pub fy: f32,
}

/// The depth (IR) camera: back-projection by a ray table (exact for any distortion) and projection with the
/// Brown-Conrady model, in f32.
#[derive(Clone, Debug)]
pub struct FusionCamera {
    /// The camera it was built from.
    pub model: CameraModel,
    /// Undistorted normalised coordinates (x/z, y/z) of every level-0 pixel centre, row-major.
    rays: Vec<[f32; 2]>,
    /// Per-level sizes and focal lengths.
    pub levels: [LevelIntrinsics; PYRAMID_LEVELS],
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    k: [f32; 5],
    distorted: bool,
}

impl FusionCamera {
    /// Builds the ray table of `model` (undistorts every pixel once).
    pub fn new(model: &CameraModel) -> Self {
        let i = &model.intrinsics;
        let (w, h) = (i.width as usize, i.height as usize);
        let mut rays = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                let xn = model.pixel_to_normalized(Point2::new(u as f64, v as f64));
                rays.push([xn.x as f32, xn.y as f32]);
            }
        }
        let mut levels =
            [LevelIntrinsics { width: w, height: h, fx: i.fx as f32, fy: i.fy as f32 }; PYRAMID_LEVELS];
        for l in 1..PYRAMID_LEVELS {
            let p = levels[l - 1];
            levels[l] =
                LevelIntrinsics { width: p.width / 2, height: p.height / 2, fx: p.fx / 2.0, fy: p.fy / 2.0 };
        }
        let d = &model.distortion;
        Self {
            model: *model,
            rays,
            levels,
            fx: i.fx as f32,
            fy: i.fy as f32,
            cx: i.cx as f32,
            cy: i.cy as f32,
            k: [d.k1 as f32, d.k2 as f32, d.p1 as f32, d.p2 as f32, d.k3 as f32],
            distorted: !d.is_zero(),
        }
    }

    /// Level-0 width, pixels.
    pub fn width(&self) -> usize {
        self.levels[0].width
    }

    /// Level-0 height, pixels.
    pub fn height(&self) -> usize {
        self.levels[0].height
    }

    /// Undistorted normalised ray (x/z, y/z) of level-0 pixel index `i` (row-major).
    #[inline]
    pub fn ray(&self, i: usize) -> [f32; 2] {
        self.rays[i]
    }

    /// Brown-Conrady distortion of normalised coordinates `(x, y)` = (X/Z, Y/Z), with `r²`; identity for an
    /// undistorted camera. Beyond `r² > 2` the polynomial folds back, which callers reject.
    #[inline(always)]
    fn distort(&self, x: f32, y: f32, r2: f32) -> (f32, f32) {
        if !self.distorted {
            return (x, y);
        }
        let [k1, k2, p1, p2, k3] = self.k;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        let dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        (x * radial + dx, y * radial + dy)
    }

    /// Projects a camera-frame point (metres) to level-0 pixel coordinates, applying distortion; `None` at or
    /// behind the camera plane, and outside the lens model's valid field (r² > 2) of a distorted camera.
    #[inline]
    pub fn project(&self, p: [f32; 3]) -> Option<[f32; 2]> {
        if p[2] <= 1e-6 {
            return None;
        }
        let inv = 1.0 / p[2];
        let (x, y) = (p[0] * inv, p[1] * inv);
        let r2 = x * x + y * y;
        // Beyond the lens model's valid field the polynomial folds back; reject instead of aliasing.
        if self.distorted && r2 > 2.0 {
            return None;
        }
        let (x, y) = self.distort(x, y, r2);
        Some([self.fx * x + self.cx, self.fy * y + self.cy])
    }

    /// [`FusionCamera::project`] of [`LANES`] points at once, given as coordinate arrays (camera frame,
    /// metres): level-0 pixel coordinates `u`, `v` and which lanes projected, the same arithmetic lane by lane
    /// (so the same bits), written without branches so that it compiles to vector instructions. Where
    /// `project` gives `None` the lane's flag is false and its coordinates are unspecified.
    #[inline(always)]
    // `!(a <= b)` rather than `a > b`: NaN coordinates pass these tests in `project` too.
    #[allow(clippy::neg_cmp_op_on_partial_ord, clippy::type_complexity)]
    pub fn project_lanes(&self, p: &[[f32; LANES]; 3]) -> ([f32; LANES], [f32; LANES], [bool; LANES]) {
        let (mut u, mut v, mut ok) = ([0.0f32; LANES], [0.0f32; LANES], [false; LANES]);
        for l in 0..LANES {
            let z = p[2][l];
            let in_front = !(z <= 1e-6);
            let inv = 1.0 / if in_front { z } else { 1.0 };
            let (x, y) = (p[0][l] * inv, p[1][l] * inv);
            let r2 = x * x + y * y;
            let (x, y) = self.distort(x, y, r2);
            u[l] = self.fx * x + self.cx;
            v[l] = self.fy * y + self.cy;
            ok[l] = in_front & !(self.distorted & (r2 > 2.0));
        }
        (u, v, ok)
    }

    /// Level-0 pixels `i0 .. i0 + n` (`n` ≤ [`LANES`]) back-projected at their depths `depth_m[i]` (metres,
    /// 0 invalid: the zero point), as coordinate arrays in the camera frame; lanes from `n` on are zero.
    #[inline(always)]
    pub fn back_project_lanes(&self, depth_m: &[f32], i0: usize, n: usize) -> [[f32; LANES]; 3] {
        let mut p = [[0.0f32; LANES]; 3];
        for (l, (&z, r)) in depth_m[i0..i0 + n].iter().zip(&self.rays[i0..i0 + n]).enumerate() {
            (p[0][l], p[1][l], p[2][l]) = (r[0] * z, r[1] * z, z);
        }
        p
    }

    /// Points (coordinate arrays) moved by `t` and projected: the moved points, their level-0 pixel
    /// coordinates u and v, and which lanes projected (see [`FusionCamera::project_lanes`]).
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    pub(crate) fn move_and_project_lanes(
        &self,
        t: &Rigid32,
        p: &[[f32; LANES]; 3],
    ) -> ([[f32; LANES]; 3], [f32; LANES], [f32; LANES], [bool; LANES]) {
        let q = t.apply_lanes(p);
        let (u, v, ok) = self.project_lanes(&q);
        (q, u, v, ok)
    }

    /// Level-0 pixel coordinates to level-`level` pixel coordinates (level pixel `i` covers level-0 pixels
    /// `i·s .. i·s + s - 1`, s = 2^level).
    #[inline]
    pub fn to_level(px: [f32; 2], level: usize) -> [f32; 2] {
        let s = (1usize << level) as f32;
        let o = 0.5 * (s - 1.0);
        [(px[0] - o) / s, (px[1] - o) / s]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fusion::math::to_lanes;
    use nalgebra::Point3;
    use robots::Kinect1Rig;

    #[test]
    fn projection_inverts_the_ray_table_with_distortion() {
        let cam = FusionCamera::new(&Kinect1Rig::nominal().ir);
        for &(u, v) in &[(0usize, 0usize), (639, 0), (320, 240), (17, 463), (639, 479)] {
            let r = cam.ray(v * 640 + u);
            let p = [r[0] * 1.7, r[1] * 1.7, 1.7];
            let px = cam.project(p).unwrap();
            assert!((px[0] - u as f32).abs() < 2e-3 && (px[1] - v as f32).abs() < 2e-3, "{px:?} vs {u},{v}");
            // Agrees with the f64 model.
            let m = cam.model.project(&Point3::new(p[0] as f64, p[1] as f64, p[2] as f64)).unwrap();
            assert!((m.x as f32 - px[0]).abs() < 1e-2);
        }
        assert!(cam.project([0.0, 0.0, -1.0]).is_none());
    }

    #[test]
    fn lane_projection_gives_the_bits_of_the_scalar_one() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let rig = Kinect1Rig::nominal();
        let mut pinhole = rig.ir;
        pinhole.distortion = robots::Distortion::NONE;
        for cam in [FusionCamera::new(&rig.ir), FusionCamera::new(&pinhole)] {
            // In view, far off-axis (outside the lens model), behind, on the camera plane, NaN.
            let mut points: Vec<[f32; 3]> = (0..4000)
                .map(|_| {
                    let z = rng.random_range(-0.5f32..4.0);
                    [rng.random_range(-2.0f32..2.0) * z.abs(), rng.random_range(-2.0f32..2.0) * z.abs(), z]
                })
                .collect();
            points.extend([[0.1, 0.1, 0.0], [0.0, 0.0, 1e-7], [f32::NAN, 0.0, 1.0], [0.0, 0.0, f32::NAN]]);
            let mut projected = 0;
            for group in points.chunks(LANES) {
                let (u, v, ok) = cam.project_lanes(&to_lanes(group.iter().copied()));
                for (l, q) in group.iter().enumerate() {
                    match cam.project(*q) {
                        Some(px) => {
                            assert!(ok[l], "{q:?}");
                            assert_eq!((px[0].to_bits(), px[1].to_bits()), (u[l].to_bits(), v[l].to_bits()));
                            projected += 1;
                        }
                        None => assert!(!ok[l], "{q:?}"),
                    }
                }
            }
            assert!(projected > 1000 && projected + 300 < points.len(), "{projected}");
        }
    }

    #[test]
    fn level_mapping_puts_block_centres_on_pixels() {
        assert_eq!(FusionCamera::to_level([0.5, 0.5], 1), [0.0, 0.0]);
        assert_eq!(FusionCamera::to_level([5.5, 1.5], 2), [1.0, 0.0]);
    }
}
