//! Registration of the colour camera's images (RGB, labels) onto the depth camera's pixels: every valid
//! depth pixel is back-projected, moved into the colour camera by the rig extrinsic and projected there,
//! with a z-buffer so that points the colour camera cannot see (it sits 2.5 cm to the side) take nothing.

use std::sync::atomic::{AtomicU32, Ordering};

use nalgebra::Isometry3;
use rayon::prelude::*;

use super::camera::{FusionCamera, LANES};
use super::math::Rigid32;
use super::simd::avx2_multiversion;
use super::surfel::NO_LABEL;

/// Depth slack of the visibility test, metres: a depth pixel counts as seen by the colour camera when it is
/// within this of the nearest depth point landing on the same colour pixel.
const VISIBILITY_SLACK_M: f32 = 0.01;

/// Reusable buffers for registering colour-camera images onto the depth camera.
#[derive(Debug)]
pub struct ColorRegistration {
    color_camera: FusionCamera,
    t_color_depth: Rigid32,
    zbuf: Vec<AtomicU32>,
    target: Vec<u32>,
    /// Depth of each mapped depth pixel in the colour camera, metres.
    zc: Vec<f32>,
}

avx2_multiversion! {
    /// Depth row `v` of [`ColorRegistration::map_pixels`]: each pixel's colour pixel (or none) into
    /// `row`, its depth in the colour camera into `zrow`, the nearest depth per colour pixel into `zbuf`.
    fn map_row(
        depth_camera: &FusionCamera,
        depth_m: &[f32],
        cam: &FusionCamera,
        t: &Rigid32,
        zbuf: &[AtomicU32],
        v: usize,
        row: &mut [u32],
        zrow: &mut [f32],
    ) {
        let (w, cw, ch) = (depth_camera.width(), cam.width(), cam.height());
        for (g, (rg, zg)) in row.chunks_mut(LANES).zip(zrow.chunks_mut(LANES)).enumerate() {
            // The group's back-projection, move and projection lane by lane (vector code).
            let i0 = v * w + g * LANES;
            let pd = depth_camera.back_project_lanes(depth_m, i0, rg.len());
            let (pc, pu, pv, projected) = cam.move_and_project_lanes(t, &pd);
            for (l, (out, zo)) in rg.iter_mut().zip(zg.iter_mut()).enumerate() {
                let z = depth_m[i0 + l];
                *out = u32::MAX;
                if z <= 0.0 || !projected[l] {
                    continue;
                }
                let p = [pc[0][l], pc[1][l], pc[2][l]];
                let px = [pu[l], pv[l]];
                let Some(j) = crate::fusion::tracking::nearest_pixel(px, cw, ch) else { continue };
                // Positive f32 order as their bit patterns; a plain load first skips the locked update
                // when a nearer point is already there.
                let zb = p[2].to_bits();
                if zb < zbuf[j].load(Ordering::Relaxed) {
                    zbuf[j].fetch_min(zb, Ordering::Relaxed);
                }
                *out = j as u32;
                *zo = p[2];
            }
        }
    }
}

impl ColorRegistration {
    /// For a colour camera at `t_depth_color` (`T_ir_rgb`: pose of the colour camera in the depth camera).
    pub fn new(
        color_camera: &robots::CameraModel,
        t_depth_color: &Isometry3<f64>,
        depth_pixels: usize,
    ) -> Self {
        let color_camera = FusionCamera::new(color_camera);
        let n = color_camera.width() * color_camera.height();
        Self {
            color_camera,
            t_color_depth: Rigid32::from_isometry(&t_depth_color.inverse()),
            zbuf: (0..n).map(|_| AtomicU32::new(u32::MAX)).collect(),
            target: vec![u32::MAX; depth_pixels],
            zc: vec![0.0; depth_pixels],
        }
    }

    /// The colour camera.
    pub fn color_camera(&self) -> &FusionCamera {
        &self.color_camera
    }

    /// Finds, for every depth pixel with depth (metres, 0 invalid), the colour pixel that sees it, or none.
    pub fn map_pixels(&mut self, depth_camera: &FusionCamera, depth_m: &[f32]) {
        self.zbuf.par_iter().for_each(|z| z.store(u32::MAX, Ordering::Relaxed));
        let (zbuf, cam, t) = (&self.zbuf, &self.color_camera, &self.t_color_depth);
        let w = depth_camera.width();
        self.target
            .par_chunks_mut(w)
            .zip(self.zc.par_chunks_mut(w))
            .enumerate()
            .for_each(|(v, (row, zrow))| map_row(depth_camera, depth_m, cam, t, zbuf, v, row, zrow));
        let zbuf = &self.zbuf;
        self.target.par_iter_mut().zip(self.zc.par_iter()).with_min_len(4096).for_each(|(out, &zc)| {
            if *out == u32::MAX {
                return;
            }
            let nearest = f32::from_bits(zbuf[*out as usize].load(Ordering::Relaxed));
            if zc > nearest + VISIBILITY_SLACK_M {
                *out = u32::MAX;
            }
        });
    }

    /// Samples a colour-camera label image (row-major ids) at the mapped pixels ([`NO_LABEL`] elsewhere).
    pub fn sample_labels(&self, labels: &[u8], out: &mut [u8]) {
        out.par_iter_mut().zip(self.target.par_iter()).for_each(|(o, &j)| {
            *o = if j == u32::MAX { NO_LABEL } else { labels[j as usize] };
        });
    }

    /// Samples a colour-camera RGB image (row-major, 3 bytes a pixel) at the mapped pixels (black elsewhere).
    pub fn sample_colors(&self, rgb: &[u8], out: &mut [[u8; 3]]) {
        out.par_iter_mut().zip(self.target.par_iter()).for_each(|(o, &j)| {
            *o = if j == u32::MAX {
                [0; 3]
            } else {
                let k = 3 * j as usize;
                [rgb[k], rgb[k + 1], rgb[k + 2]]
            };
        });
    }

    /// Whether depth pixel `i` got a colour pixel in the last [`ColorRegistration::map_pixels`].
    pub fn is_mapped(&self, i: usize) -> bool {
        self.target[i] != u32::MAX
    }
}
