//! The map's predicted view: surfels splatted into the depth camera at a pose with a z-buffer, giving the
//! vertex, normal and intensity maps tracking aligns to, and the surfel index map fusion associates with.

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
/// the image (`px` > -1 in both coordinates).
#[inline(always)]
fn for_footprint(px: [f32; 2], w: usize, h: usize, mut f: impl FnMut(usize, f32)) {
    // floor(x) = trunc(x + 1) - 1 for x > -1, without a libm call.
    let (u0, v0) = ((px[0] + 1.0) as i64 - 1, (px[1] + 1.0) as i64 - 1);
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

/// Per-chunk z-buffers: the surfels are split into as many contiguous chunks as rayon has threads, each
/// splats into its own buffers without atomics, and the buffers are merged by `min` (order-free, so the
/// result does not depend on the split).
#[derive(Debug, Default)]
struct ChunkBuffers {
    zmin: Vec<u32>,
    key: Vec<u64>,
}

/// Buffers of the predicted view, reused every frame.
#[derive(Debug)]
pub struct Prediction {
    chunks: Vec<ChunkBuffers>,
    zmin: Vec<u32>,
    key: Vec<u64>,
    projected: Vec<[f32; 3]>,
    /// Surfel index per level-0 pixel ([`NO_SURFEL`] for none).
    pub index: Vec<u32>,
    /// Vertex/normal/intensity pyramid of the prediction, in the camera frame of `t_world_camera`.
    pub maps: MapPyramid,
    /// Pose the prediction was made at (`T_world_ir`).
    pub t_world_camera: Isometry3<f64>,
    /// False until the first prediction.
    pub valid: bool,
    /// Time the last [`Prediction::render`] spent on the pyramid of the view, milliseconds.
    pub pyramid_ms: f64,
}

/// Element-wise minimum of `parts` into `out`, by rows in parallel.
fn merge_min<T: Copy + Ord + Send + Sync>(parts: &[&[T]], out: &mut [T], w: usize) {
    out.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
        let lo = v * w;
        row.copy_from_slice(&parts[0][lo..lo + row.len()]);
        for p in &parts[1..] {
            for (o, &x) in row.iter_mut().zip(&p[lo..lo + w]) {
                *o = (*o).min(x);
            }
        }
    });
}

impl Prediction {
    /// Buffers for `camera`.
    pub fn new(camera: &FusionCamera) -> Self {
        let n = camera.width() * camera.height();
        Self {
            chunks: Vec::new(),
            zmin: vec![u32::MAX; n],
            key: vec![u64::MAX; n],
            projected: Vec::new(),
            index: vec![NO_SURFEL; n],
            maps: MapPyramid::new(camera),
            t_world_camera: Isometry3::identity(),
            valid: false,
            pyramid_ms: 0.0,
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
        let n = w * h;
        let t_cw = Rigid32::from_isometry(&t_world_camera.inverse());
        // Pass 1: nearest depth per pixel over each surfel's 2x2 footprint. Pass 2: among the surfels within
        // a depth tolerance of that nearest one, the one projecting closest to the pixel centre wins (a pure
        // z-test would prefer whichever neighbour's quantised depth happens to be smaller: a bias towards the
        // camera).
        let threads = rayon::current_num_threads().clamp(1, 8);
        let chunk_len = surfels.len().div_ceil(threads).max(1);
        // One chunk per `chunk_len` surfels (at least one, so the merge has a part even for an empty map).
        self.chunks.resize_with(surfels.len().div_ceil(chunk_len).max(1), ChunkBuffers::default);
        self.projected.resize(surfels.len(), [f32::NAN; 3]);
        if surfels.is_empty() {
            let c = &mut self.chunks[0];
            c.zmin.clear();
            c.zmin.resize(n, u32::MAX);
            c.key.clear();
            c.key.resize(n, u64::MAX);
        }
        self.chunks.par_iter_mut().zip(self.projected.par_chunks_mut(chunk_len)).enumerate().for_each(
            |(c, (buf, proj))| {
                buf.zmin.clear();
                buf.zmin.resize(n, u32::MAX);
                let lo = c * chunk_len;
                for (k, out) in proj.iter_mut().enumerate() {
                    let s = &surfels[lo + k];
                    *out = [f32::NAN; 3];
                    let p = t_cw.apply(s.position);
                    if p[2] < min_depth_m {
                        continue;
                    }
                    let nc = t_cw.rotate(s.normal);
                    if dot(nc, p) > 0.0 {
                        continue; // seen from behind
                    }
                    let Some(px) = camera.project(p) else { continue };
                    if !(px[0] > -1.0 && px[1] > -1.0 && px[0] < w as f32 && px[1] < h as f32) {
                        continue;
                    }
                    *out = [px[0], px[1], p[2]];
                    let zb = p[2].to_bits();
                    let zmin = &mut buf.zmin;
                    for_footprint(px, w, h, |j, _| zmin[j] = zmin[j].min(zb));
                }
            },
        );
        {
            let parts: Vec<&[u32]> = self.chunks.iter().map(|c| &c.zmin[..]).collect();
            merge_min(&parts, &mut self.zmin, w);
        }
        let zmin = &self.zmin;
        self.chunks.par_iter_mut().zip(self.projected.par_chunks(chunk_len)).enumerate().for_each(
            |(c, (buf, proj))| {
                buf.key.clear();
                buf.key.resize(n, u64::MAX);
                let lo = c * chunk_len;
                for (k, pr) in proj.iter().enumerate() {
                    if pr[2].is_nan() {
                        continue;
                    }
                    let z = pr[2];
                    let idx = (lo + k) as u64;
                    let key = &mut buf.key;
                    for_footprint([pr[0], pr[1]], w, h, |j, d2| {
                        let near = f32::from_bits(zmin[j]);
                        if z <= near + (0.01f32).max(0.02 * near) {
                            let kj = (((d2 * 1e6) as u64) << 32) | idx;
                            key[j] = key[j].min(kj);
                        }
                    });
                }
            },
        );
        {
            let parts: Vec<&[u64]> = self.chunks.iter().map(|c| &c.key[..]).collect();
            merge_min(&parts, &mut self.key, w);
        }
        let zbuf = &self.key;
        let l0 = &mut self.maps.levels[0];
        l0.vertex
            .par_chunks_mut(w)
            .zip(l0.normal.par_chunks_mut(w))
            .zip(l0.intensity.par_chunks_mut(w))
            .zip(self.index.par_chunks_mut(w))
            .enumerate()
            .for_each(|(v, (((vrow, nrow), irow), xrow))| {
                for u in 0..w {
                    let key = zbuf[v * w + u];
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
        let t_pyr = std::time::Instant::now();
        self.maps.build_from_level0(intensity != PredictedIntensity::None, true);
        self.pyramid_ms = t_pyr.elapsed().as_secs_f64() * 1e3;
        self.t_world_camera = *t_world_camera;
        self.valid = true;
    }
}
