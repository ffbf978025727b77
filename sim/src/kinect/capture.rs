//! `Kinect1Sim::capture`: one simulated Kinect1 frame (RGB, depth, joints) and its ground truth.

use image::{GrayImage, ImageBuffer, Luma, Rgb, RgbImage};
use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use robots::sensor::{DepthImage, Frame, FrameTruth, JointState, ObjectTruth};
use robots::{CameraModel, Intrinsics, Kinect1Rig};

use super::noise::{noisy_depth, NoiseParams};
use crate::render::fastmath::{floor_i64, round_i64};
use crate::render::{render_view, LayoutCache, RenderOptions, RenderScene, ViewBuffers};

/// A simulated Kinect1. `rig` is the *true* device (e.g. `Kinect1Rig::nominal().perturbed(seed)`): images
/// are rendered with its intrinsics, distortion and extrinsics, whatever calibration perception assumes.
#[derive(Clone, Debug)]
pub struct Kinect1Sim {
    /// The true device.
    pub rig: Kinect1Rig,
    /// Noise model.
    pub params: NoiseParams,
    /// Seed of every random effect; each frame draws from a stream keyed by (seed, frame index).
    pub seed: u64,
}

/// The renders behind one capture, for callers that want more than the images (normals, float depth).
#[derive(Clone, Debug)]
pub struct CaptureViews {
    /// Ideal render from the IR camera (depth, normals, labels).
    pub ir: ViewBuffers,
    /// Render from the RGB camera (colour, labels).
    pub rgb: ViewBuffers,
    /// Depth render from the projector (empty in ideal mode, which needs no shadow test).
    pub projector: Option<ViewBuffers>,
}

fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// Random stream of one part of one frame (rows are separate streams so they can be drawn in parallel and
/// still give the same numbers on any number of threads).
fn stream(seed: u64, index: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(splitmix64(seed ^ splitmix64(index)));
    rng.set_stream(stream);
    rng
}

const RGB_STREAMS: u64 = 1 << 32;
const FRAME_STREAM: u64 = 1 << 40;

/// sRGB encoding of a linear value in [0, 1].
fn srgb(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Entries of the sRGB table: linear steps of 1/16383, under 0.2 of an 8-bit level even where the curve is
/// steepest (slope 12.92 near black).
const SRGB_LUT_SIZE: usize = 16384;

/// sRGB × 255 of linear values `i / (SRGB_LUT_SIZE - 1)` (a `powf` per channel would dominate the RGB pass).
fn srgb_lut() -> &'static [f32] {
    static LUT: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    LUT.get_or_init(|| {
        (0..SRGB_LUT_SIZE).map(|i| 255.0 * srgb(i as f32 / (SRGB_LUT_SIZE - 1) as f32)).collect()
    })
}

impl Kinect1Sim {
    /// A simulator of the device `rig` with noise `params` and `seed`.
    pub fn new(rig: Kinect1Rig, params: NoiseParams, seed: u64) -> Self {
        Self { rig, params, seed }
    }

    /// The projector modelled as a pinhole "camera" with the IR camera's focal lengths and a 15 % wider
    /// field of view (its dot pattern covers slightly more than the IR camera sees).
    pub fn projector_camera(&self) -> CameraModel {
        let k = self.rig.ir.intrinsics;
        let (w, h) = ((k.width as f64 * 1.15).round() as u32, (k.height as f64 * 1.15).round() as u32);
        CameraModel::pinhole(Intrinsics {
            width: w,
            height: h,
            fx: k.fx,
            fy: k.fy,
            cx: (w as f64 - 1.0) / 2.0,
            cy: (h as f64 - 1.0) / 2.0,
        })
    }

    /// Captures frame `index` at `time_s` with the IR camera at `t_world_ir` (pose of the IR optical frame
    /// in the world); `joints` is copied into the frame. Returns the sensor frame and its ground truth.
    pub fn capture(
        &self,
        scene: &RenderScene,
        t_world_ir: &Isometry3<f64>,
        index: u64,
        time_s: f64,
        joints: JointState,
    ) -> (Frame, FrameTruth) {
        let (frame, truth, _) = self.capture_with_views(scene, t_world_ir, index, time_s, joints);
        (frame, truth)
    }

    /// [`Kinect1Sim::capture`], also returning the underlying renders.
    pub fn capture_with_views(
        &self,
        scene: &RenderScene,
        t_world_ir: &Isometry3<f64>,
        index: u64,
        time_s: f64,
        joints: JointState,
    ) -> (Frame, FrameTruth, CaptureViews) {
        let rig = &self.rig;
        let t_world_rgb = t_world_ir * rig.t_ir_rgb;
        let ir =
            render_view(scene, &rig.ir, t_world_ir, &RenderOptions { shading: false, ..Default::default() });
        let rgb = render_view(
            scene,
            &rig.rgb,
            &t_world_rgb,
            &RenderOptions { normals: false, ..Default::default() },
        );
        let projector = (!self.params.no_noise).then(|| {
            let t_world_projector = t_world_ir * rig.t_ir_projector;
            render_view(scene, &self.projector_camera(), &t_world_projector, &RenderOptions::depth_only())
        });
        self.capture_from_views(scene, t_world_ir, CaptureViews { ir, rgb, projector }, index, time_s, joints)
    }

    /// The sensor frame and ground truth from renders made elsewhere (e.g. by the GPU renderer): `views.ir`
    /// from the IR camera at `t_world_ir` (normals on, shading off), `views.rgb` from the RGB camera at
    /// `t_world_ir * rig.t_ir_rgb` (shading on), `views.projector` from [`Kinect1Sim::projector_camera`] at
    /// `t_world_ir * rig.t_ir_projector` (depth only; `None` in ideal mode). The noise model is the same as
    /// [`Kinect1Sim::capture`]'s.
    pub fn capture_from_views(
        &self,
        scene: &RenderScene,
        t_world_ir: &Isometry3<f64>,
        views: CaptureViews,
        index: u64,
        time_s: f64,
        joints: JointState,
    ) -> (Frame, FrameTruth, CaptureViews) {
        let rig = &self.rig;
        let t_world_rgb = t_world_ir * rig.t_ir_rgb;
        let CaptureViews { ir, rgb, projector } = views;
        let depth_mm = self.depth_image(&ir, projector.as_ref(), index);
        let rgb_image = self.rgb_image(&rgb, index);
        let (iw, ih) = (ir.width, ir.height);
        let (cw, ch) = (rgb.width, rgb.height);
        let truth = FrameTruth {
            labels_rgb: GrayImage::from_raw(cw, ch, rgb.class_id.clone()).expect("sized by the camera"),
            labels_ir: GrayImage::from_raw(iw, ih, ir.class_id.clone()).expect("sized by the camera"),
            instances_rgb: ImageBuffer::<Luma<u16>, Vec<u16>>::from_raw(cw, ch, rgb.instance_id.clone())
                .expect("sized by the camera"),
            rig: *rig,
            t_world_ir: *t_world_ir,
            t_world_rgb,
            objects: scene
                .items
                .iter()
                .filter(|it| !it.is_robot)
                .map(|it| ObjectTruth {
                    name: it.name.clone(),
                    class_id: it.class_id,
                    instance_id: it.instance_id,
                    t_world_object: it.t_world_item,
                })
                .collect(),
        };
        let frame = Frame { index, time_s, rgb: rgb_image, depth_mm, joints };
        (frame, truth, CaptureViews { ir, rgb, projector })
    }

    /// The depth image (mm, 0 = invalid) from the ideal IR render and, with noise, the projector render.
    fn depth_image(&self, ir: &ViewBuffers, projector: Option<&ViewBuffers>, index: u64) -> DepthImage {
        let (w, h) = (ir.width as usize, ir.height as usize);
        let (zmin, zmax) = (self.rig.min_range_m, self.rig.max_range_m);
        let to_mm = |z: f64| -> u16 {
            if z >= zmin && z <= zmax {
                (z * 1000.0 + 0.5) as u16
            } else {
                0
            }
        };
        let mut out = vec![0u16; w * h];
        match projector {
            None => {
                out.par_iter_mut().zip(ir.depth_m.par_iter()).for_each(|(o, &z)| *o = to_mm(z as f64));
            }
            Some(proj) => {
                let p = &self.params;
                let layout = LayoutCache::global().get(&self.rig.ir);
                let xn = &layout.pixel_xn;
                let edges = edge_mask(ir, p);
                let lit = self.lit_mask(ir, proj, xn);
                let focal = self.rig.ir.intrinsics.fx;
                let baseline = self.rig.baseline_m();
                let z_at = |u: usize, v: usize| ir.depth_m[v * w + u] as f64;
                out.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
                    let mut rng = stream(self.seed, index, v as u64);
                    for (u, o) in row.iter_mut().enumerate() {
                        let i = v * w + u;
                        // Pixels dropped by deterministic tests draw nothing: the stream stays reproducible
                        // (the tests depend only on the ideal render) and empty pixels cost nothing.
                        if ir.depth_m[i] <= 0.0 || !lit[i] || edges[i] == EDGE {
                            continue;
                        }
                        if edges[i] == FRINGE && rng.random::<f64>() < p.edge_fringe_prob {
                            continue;
                        }
                        let du: f64 = rng.sample::<f64, _>(StandardNormal) * p.pixel_shift_sigma_px;
                        let dv: f64 = rng.sample::<f64, _>(StandardNormal) * p.pixel_shift_sigma_px;
                        let g: f64 = rng.sample(StandardNormal);
                        let n = ir.normal_camera[i];
                        let ray = Vector3::new(xn[i][0], xn[i][1], 1.0).normalize();
                        let cos = (n[0] as f64 * ray.x + n[1] as f64 * ray.y + n[2] as f64 * ray.z).abs();
                        let theta = cos.min(1.0).acos();
                        if theta > p.max_incidence_rad {
                            continue;
                        }
                        let Some(z) = shifted_depth(&z_at, w, h, u as f64 + du, v as f64 + dv, p) else {
                            continue;
                        };
                        if let Some(zn) = noisy_depth(p, z, theta, focal, baseline, g) {
                            *o = to_mm(zn);
                        }
                    }
                });
            }
        }
        ImageBuffer::from_raw(w as u32, h as u32, out).expect("sized by the camera")
    }

    /// True where the projector sees the surface point of an IR pixel (not in a projector shadow, inside the
    /// projected pattern).
    fn lit_mask(&self, ir: &ViewBuffers, proj: &ViewBuffers, xn: &[[f64; 2]]) -> Vec<bool> {
        let pc = self.projector_camera();
        let k = pc.intrinsics;
        let (pw, ph) = (proj.width as i64, proj.height as i64);
        let t_projector_ir = self.rig.t_ir_projector.inverse();
        let p = &self.params;
        ir.depth_m
            .par_iter()
            .enumerate()
            .map(|(i, &z)| {
                if z <= 0.0 {
                    return false;
                }
                let z = z as f64;
                let q = t_projector_ir * Point3::new(xn[i][0] * z, xn[i][1] * z, z);
                if q.z <= 0.0 {
                    return false;
                }
                let (up, vp) = (k.fx * q.x / q.z + k.cx, k.fy * q.y / q.z + k.cy);
                if !(up >= -0.5 && vp >= -0.5 && up < pw as f64 - 0.5 && vp < ph as f64 - 0.5) {
                    return false;
                }
                let tol = p.shadow_tol_m + p.shadow_tol_frac * q.z;
                let (u0, v0) = (floor_i64(up), floor_i64(vp));
                for (a, b) in [(u0, v0), (u0 + 1, v0), (u0, v0 + 1), (u0 + 1, v0 + 1)] {
                    if a < 0 || b < 0 || a >= pw || b >= ph {
                        continue;
                    }
                    let d = proj.depth_m[(b * pw + a) as usize] as f64;
                    if d > 0.0 && q.z <= d + tol {
                        return true;
                    }
                }
                false
            })
            .collect()
    }

    /// The 8-bit RGB image: exposure gain (per frame), sRGB encoding, per-pixel noise (all seeded).
    fn rgb_image(&self, view: &ViewBuffers, index: u64) -> RgbImage {
        let (w, h) = (view.width as usize, view.height as usize);
        let p = &self.params;
        let gain = if p.no_noise {
            1.0
        } else {
            let g: f64 = stream(self.seed, index, FRAME_STREAM).sample(StandardNormal);
            (g * p.exposure_sigma).exp() as f32
        };
        let mut out = vec![0u8; w * h * 3];
        let lut = srgb_lut();
        let sigma = p.rgb_sigma_levels as f32;
        let scale = (SRGB_LUT_SIZE - 1) as f32;
        out.par_chunks_mut(w * 3).enumerate().for_each(|(v, row)| {
            let mut rng = stream(self.seed, index, RGB_STREAMS + v as u64);
            for u in 0..w {
                let c = view.rgb[v * w + u];
                for ch in 0..3 {
                    let mut x = lut[((c[ch] * gain).clamp(0.0, 1.0) * scale + 0.5) as usize];
                    if !p.no_noise {
                        x += approx_normal(rng.next_u64()) * sigma;
                    }
                    row[u * 3 + ch] = (x + 0.5).clamp(0.0, 255.0) as u8; // round half up
                }
            }
        });
        ImageBuffer::<Rgb<u8>, Vec<u8>>::from_raw(w as u32, h as u32, out).expect("sized by the camera")
    }
}

/// A standard normal deviate, approximately (Irwin-Hall: the sum of the four 16-bit uniforms in `r`,
/// centred and scaled to unit variance; tails end at ±3.46σ). Enough for colour noise, and one random word
/// per deviate instead of a ziggurat draw in the per-channel loop.
#[inline]
fn approx_normal(r: u64) -> f32 {
    let sum = (r & 0xffff) + ((r >> 16) & 0xffff) + ((r >> 32) & 0xffff) + (r >> 48);
    (sum as f32 / 65536.0 - 2.0) * 3f32.sqrt()
}

/// Edge classes of [`edge_mask`].
const EDGE: u8 = 2;
const FRINGE: u8 = 1;

/// Marks depth-edge pixels (a 4-neighbour across a jump, or empty) as `EDGE` and their 8-neighbours as
/// `FRINGE`.
fn edge_mask(ir: &ViewBuffers, p: &NoiseParams) -> Vec<u8> {
    let (w, h) = (ir.width as usize, ir.height as usize);
    let z = &ir.depth_m;
    let is_edge: Vec<bool> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let zi = z[i] as f64;
            if zi <= 0.0 {
                return false;
            }
            let (u, v) = (i % w, i / w);
            let jump = (p.edge_jump_frac * zi).max(p.edge_jump_min_m);
            let mut nb = [None; 4];
            if u > 0 {
                nb[0] = Some(i - 1);
            }
            if u + 1 < w {
                nb[1] = Some(i + 1);
            }
            if v > 0 {
                nb[2] = Some(i - w);
            }
            if v + 1 < h {
                nb[3] = Some(i + w);
            }
            nb.iter().flatten().any(|&j| {
                let zj = z[j] as f64;
                zj <= 0.0 || (zi - zj).abs() > jump
            })
        })
        .collect();
    (0..w * h)
        .into_par_iter()
        .map(|i| {
            if is_edge[i] {
                return EDGE;
            }
            let (u, v) = ((i % w) as i64, (i / w) as i64);
            for dv in -1..=1 {
                for du in -1..=1 {
                    let (a, b) = (u + du, v + dv);
                    if a >= 0
                        && b >= 0
                        && (a as usize) < w
                        && (b as usize) < h
                        && is_edge[b as usize * w + a as usize]
                    {
                        return FRINGE;
                    }
                }
            }
            0
        })
        .collect()
}

/// The ideal depth read at a sub-pixel position: bilinear when the four neighbours are valid and within an
/// edge jump of each other (one surface), else the nearest pixel. `None` when that is empty or outside.
fn shifted_depth(
    z_at: &dyn Fn(usize, usize) -> f64,
    w: usize,
    h: usize,
    u: f64,
    v: f64,
    p: &NoiseParams,
) -> Option<f64> {
    let (ur, vr) = (round_i64(u), round_i64(v));
    if ur < 0 || vr < 0 || ur >= w as i64 || vr >= h as i64 {
        return None;
    }
    let nearest = z_at(ur as usize, vr as usize);
    let (u0, v0) = (floor_i64(u) as f64, floor_i64(v) as f64);
    if u0 >= 0.0 && v0 >= 0.0 && u0 + 1.0 < w as f64 && v0 + 1.0 < h as f64 {
        let (a, b) = (u0 as usize, v0 as usize);
        let q = [z_at(a, b), z_at(a + 1, b), z_at(a, b + 1), z_at(a + 1, b + 1)];
        let lo = q.iter().copied().fold(f64::MAX, f64::min);
        let hi = q.iter().copied().fold(f64::MIN, f64::max);
        if lo > 0.0 && hi - lo <= (p.edge_jump_frac * lo).max(p.edge_jump_min_m) {
            let (fu, fv) = (u - u0, v - v0);
            let top = q[0] * (1.0 - fu) + q[1] * fu;
            let bottom = q[2] * (1.0 - fu) + q[3] * fu;
            return Some(top * (1.0 - fv) + bottom * fv);
        }
    }
    (nearest > 0.0).then_some(nearest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approx_normal_has_unit_variance() {
        let mut rng = stream(1, 2, 3);
        let x: Vec<f64> = (0..200_000).map(|_| approx_normal(rng.next_u64()) as f64).collect();
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / x.len() as f64;
        assert!(mean.abs() < 0.01 && (var - 1.0).abs() < 0.02, "{mean} {var}");
    }

    #[test]
    fn srgb_table_matches_the_curve() {
        let lut = srgb_lut();
        for i in [0usize, 1, 50, 1000, 8000, SRGB_LUT_SIZE - 1] {
            let x = i as f32 / (SRGB_LUT_SIZE - 1) as f32;
            assert!((lut[i] - 255.0 * srgb(x)).abs() < 1e-3);
        }
        assert!((lut[SRGB_LUT_SIZE - 1] - 255.0).abs() < 1e-3);
    }
}
