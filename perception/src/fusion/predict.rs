//! The map's predicted view: surfels splatted into the depth camera at a pose with a z-buffer, giving the
//! vertex, normal and intensity maps tracking aligns to, and the surfel index map fusion associates with.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

use nalgebra::Isometry3;
use rayon::prelude::*;

use super::camera::FusionCamera;
use super::math::{dot, Rigid32};
use super::pyramid::MapPyramid;
use super::surfel::{Surfel, MAX_LABELS};

/// Index-map entry of a pixel no surfel covers.
pub const NO_SURFEL: u32 = u32::MAX;

/// What the predicted view's intensity map holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PredictedIntensity {
    /// Nothing (ICP only).
    None,
    /// Label id x scale.
    Label(f32),
    /// Grey level of the surfel colour, 0..1.
    Grey,
}

/// Grey level (0..1) of an 8-bit RGB colour (ITU-R BT.601 weights).
#[inline]
pub fn grey(c: [u8; 3]) -> f32 {
    (0.299 * c[0] as f32 + 0.587 * c[1] as f32 + 0.114 * c[2] as f32) * (1.0 / 255.0)
}

/// Calls `f(pixel index, squared distance to the pixel centre)` for the 2x2 pixels around `px` inside
/// the image.
#[inline]
fn for_footprint(px: [f32; 2], w: usize, h: usize, mut f: impl FnMut(usize, f32)) {
    let (u0, v0) = (px[0].floor() as i64, px[1].floor() as i64);
    for v in v0..v0 + 2 {
        if v < 0 || v >= h as i64 {
            continue;
        }
        for u in u0..u0 + 2 {
            if u < 0 || u >= w as i64 {
                continue;
            }
            let (du, dv) = (px[0] - u as f32, px[1] - v as f32);
            f(v as usize * w + u as usize, du * du + dv * dv);
        }
    }
}

/// Buffers of the predicted view, reused every frame.
#[derive(Debug)]
pub struct Prediction {
    zmin: Vec<AtomicU32>,
    zbuf: Vec<AtomicU64>,
    projected: Vec<[f32; 3]>,
    /// Surfel index per level-0 pixel ([`NO_SURFEL`] for none).
    pub index: Vec<u32>,
    /// Vertex/normal/intensity pyramid of the prediction, in the camera frame of `t_world_camera`.
    pub maps: MapPyramid,
    /// Pose the prediction was made at (`T_world_ir`).
    pub t_world_camera: Isometry3<f64>,
    /// False until the first prediction.
    pub valid: bool,
}

impl Prediction {
    /// Buffers for `camera`.
    pub fn new(camera: &FusionCamera) -> Self {
        let n = camera.width() * camera.height();
        Self {
            zmin: (0..n).map(|_| AtomicU32::new(u32::MAX)).collect(),
            zbuf: (0..n).map(|_| AtomicU64::new(u64::MAX)).collect(),
            projected: Vec::new(),
            index: vec![NO_SURFEL; n],
            maps: MapPyramid::new(camera),
            t_world_camera: Isometry3::identity(),
            valid: false,
        }
    }

    /// Renders `surfels` from `t_world_camera`: each surfel in front of the camera and facing it covers the
    /// 2x2 pixels around its projection (its radius is at least √2 pixels where it was made), nearest wins.
    pub fn render(
        &mut self,
        camera: &FusionCamera,
        surfels: &[Surfel],
        t_world_camera: &Isometry3<f64>,
        min_depth_m: f32,
        intensity: PredictedIntensity,
    ) {
        let (w, h) = (camera.width(), camera.height());
        let t_cw = Rigid32::from_isometry(&t_world_camera.inverse());
        // Pass 1: nearest depth per pixel over each surfel's 2x2 footprint. Pass 2: among the surfels within
        // a depth tolerance of that nearest one, the one projecting closest to the pixel centre wins (a pure
        // z-test would prefer whichever neighbour's quantised depth happens to be smaller: a bias towards the
        // camera).
        self.zmin.par_iter().for_each(|z| z.store(u32::MAX, Ordering::Relaxed));
        self.zbuf.par_iter().for_each(|z| z.store(u64::MAX, Ordering::Relaxed));
        self.projected.resize(surfels.len(), [f32::NAN; 3]);
        let zmin = &self.zmin;
        self.projected.par_iter_mut().zip(surfels.par_iter()).with_min_len(4096).for_each(|(out, s)| {
            *out = [f32::NAN; 3];
            let p = t_cw.apply(s.position);
            if p[2] < min_depth_m {
                return;
            }
            let n = t_cw.rotate(s.normal);
            if dot(n, p) > 0.0 {
                return; // seen from behind
            }
            let Some(px) = camera.project(p) else { return };
            let (u0, v0) = (px[0].floor(), px[1].floor());
            if u0 < -1.0 || v0 < -1.0 || u0 >= w as f32 || v0 >= h as f32 {
                return;
            }
            *out = [px[0], px[1], p[2]];
            for_footprint(px, w, h, |j, _| {
                zmin[j].fetch_min(p[2].to_bits(), Ordering::Relaxed);
            });
        });
        let zbuf = &self.zbuf;
        self.projected.par_iter().enumerate().with_min_len(4096).for_each(|(idx, pr)| {
            if pr[2].is_nan() {
                return;
            }
            let z = pr[2];
            for_footprint([pr[0], pr[1]], w, h, |j, d2| {
                let near = f32::from_bits(zmin[j].load(Ordering::Relaxed));
                if z <= near + (0.01f32).max(0.02 * near) {
                    let key = (((d2 * 1e6) as u64) << 32) | idx as u64;
                    zbuf[j].fetch_min(key, Ordering::Relaxed);
                }
            });
        });
        let l0 = &mut self.maps.levels[0];
        l0.vertex
            .par_chunks_mut(w)
            .zip(l0.normal.par_chunks_mut(w))
            .zip(l0.intensity.par_chunks_mut(w))
            .zip(self.index.par_chunks_mut(w))
            .enumerate()
            .for_each(|(v, (((vrow, nrow), irow), xrow))| {
                for u in 0..w {
                    let key = zbuf[v * w + u].load(Ordering::Relaxed);
                    if key == u64::MAX {
                        vrow[u] = [0.0; 3];
                        nrow[u] = [0.0; 3];
                        irow[u] = f32::NAN;
                        xrow[u] = NO_SURFEL;
                        continue;
                    }
                    let idx = (key & 0xffff_ffff) as usize;
                    let s = &surfels[idx];
                    vrow[u] = t_cw.apply(s.position);
                    nrow[u] = t_cw.rotate(s.normal);
                    xrow[u] = idx as u32;
                    irow[u] = match intensity {
                        PredictedIntensity::None => f32::NAN,
                        PredictedIntensity::Label(scale) => {
                            if (s.label as usize) < MAX_LABELS {
                                s.label as f32 * scale
                            } else {
                                f32::NAN
                            }
                        }
                        PredictedIntensity::Grey => grey(s.color),
                    };
                }
            });
        self.maps.build_from_level0(intensity != PredictedIntensity::None, true);
        self.t_world_camera = *t_world_camera;
        self.valid = true;
    }
}
