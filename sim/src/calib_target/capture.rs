//! Rendering one calibration pose: the RGB image (room light) and the IR intensity image (lit by the
//! Kinect's IR projector), both with the true cameras, anti-aliased by supersampling, with grey-level
//! noise, plus the joint state as the encoders report it.

use image::{GrayImage, Luma, Rgb, RgbImage};
use nalgebra::{Isometry3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use robots::{CameraModel, KinematicTree};

use super::board::TargetBoard;
use super::poses::CalibPose;
use super::truth::CalibTruth;
use super::CalibSceneError;
use crate::render::{render_view, DirectionalLight, RenderOptions, RenderScene};

/// Settings of [`capture`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaptureOptions {
    /// Supersampling factor per axis (box filter back to the camera resolution); 1 = one ray per pixel.
    pub supersample: u32,
    /// Grey-level noise σ of the RGB image (8-bit levels).
    pub rgb_noise: f64,
    /// Grey-level noise σ of the IR image (8-bit levels).
    pub ir_noise: f64,
    /// Joint encoder noise σ added to every reported joint (rad).
    pub encoder_noise_rad: f64,
    /// Seed of the noise (combined with the pose index).
    pub seed: u64,
}

impl Default for CaptureOptions {
    fn default() -> Self {
        Self { supersample: 3, rgb_noise: 2.0, ir_noise: 3.0, encoder_noise_rad: 1e-4, seed: 7 }
    }
}

/// One pose's images and ground truth.
#[derive(Clone, Debug)]
pub struct CalibCapture {
    /// True system configuration.
    pub q_true: Vec<f64>,
    /// Configuration as the encoders report it (true + noise).
    pub q_measured: Vec<f64>,
    /// RGB image (sRGB, 8 bit).
    pub rgb: RgbImage,
    /// IR intensity image (linear, 8 bit).
    pub ir: GrayImage,
    /// True `T_root_ir`.
    pub t_root_ir: Isometry3<f64>,
    /// True `T_root_rgb`.
    pub t_root_rgb: Isometry3<f64>,
    /// True `T_root_target`.
    pub t_root_target: Isometry3<f64>,
}

/// The camera rendering `camera` at `s` times the resolution: pixel (j, i) of the big image covers the
/// original coordinate ((j - (s-1)/2) / s, ...), so an s x s box average lands on the original pixel centre.
pub fn supersampled(camera: &CameraModel, s: u32) -> CameraModel {
    let mut c = *camera;
    let f = s as f64;
    let k = &mut c.intrinsics;
    k.width *= s;
    k.height *= s;
    k.fx *= f;
    k.fy *= f;
    k.cx = k.cx * f + (f - 1.0) / 2.0;
    k.cy = k.cy * f + (f - 1.0) / 2.0;
    c
}

/// Renders linear grey intensity (mean of the channels) of `scene` at the camera's resolution.
fn render_grey(
    scene: &RenderScene,
    camera: &CameraModel,
    t_root_camera: &Isometry3<f64>,
    s: u32,
) -> Vec<f32> {
    let s = s.max(1);
    let big = supersampled(camera, s);
    let opts = RenderOptions { normals: false, shading: true, ..RenderOptions::default() };
    let view = render_view(scene, &big, t_root_camera, &opts);
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let bw = w * s as usize;
    let mut out = vec![0.0f32; w * h];
    let norm = 1.0 / (s * s) as f32;
    for v in 0..h {
        for u in 0..w {
            let mut acc = 0.0;
            for dy in 0..s as usize {
                for dx in 0..s as usize {
                    let c = view.rgb[(v * s as usize + dy) * bw + u * s as usize + dx];
                    acc += (c[0] + c[1] + c[2]) / 3.0;
                }
            }
            out[v * w + u] = acc * norm;
        }
    }
    out
}

/// Renders pose `index` of a pose set: RGB under room light (from above, plus ambient), IR under the
/// projector (a light along the projector's optical axis, little ambient, dark background).
pub fn capture(
    tree: &KinematicTree,
    truth: &CalibTruth,
    board: &TargetBoard,
    pose: &CalibPose,
    index: usize,
    opts: &CaptureOptions,
) -> Result<CalibCapture, CalibSceneError> {
    let q = &pose.q;
    if q.len() != tree.num_positions() {
        return Err(CalibSceneError::Input(format!(
            "pose has {} joints, model {}",
            q.len(),
            tree.num_positions()
        )));
    }
    let t_root_ir = truth.t_root_camera(tree, q, false)?;
    let t_root_rgb = truth.t_root_camera(tree, q, true)?;
    let t_root_target = truth.t_root_target(tree, q)?;
    let item = board.render_item(t_root_target, 0.85);
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ index as u64);
    let gauss =
        |sigma: f64| Normal::new(0.0, sigma.max(0.0)).unwrap_or_else(|_| Normal::new(0.0, 0.0).unwrap());

    let room = RenderScene {
        items: vec![item.clone()],
        ambient: 0.45,
        lights: vec![DirectionalLight {
            direction_world: Vector3::new(0.3, 0.2, -1.0).normalize(),
            intensity: 0.6,
            color: [1.0, 0.97, 0.92],
        }],
        background_rgb: [0.35, 0.33, 0.30],
    };
    let grey = render_grey(&room, &truth.rig.rgb, &t_root_rgb, opts.supersample);
    let n_rgb = gauss(opts.rgb_noise);
    let (w, h) = (truth.rig.rgb.width(), truth.rig.rgb.height());
    let mut rgb = RgbImage::new(w, h);
    for (i, px) in rgb.pixels_mut().enumerate() {
        let srgb = grey[i].clamp(0.0, 1.0).powf(1.0 / 2.2) as f64 * 255.0;
        let base = srgb + n_rgb.sample(&mut rng);
        // A faint warm tint so the image is colour, not grey.
        *px = Rgb([
            (base * 1.02).round().clamp(0.0, 255.0) as u8,
            base.round().clamp(0.0, 255.0) as u8,
            (base * 0.95).round().clamp(0.0, 255.0) as u8,
        ]);
    }

    let t_root_projector = t_root_ir * truth.rig.t_ir_projector;
    let projector = RenderScene {
        items: vec![item],
        ambient: 0.08,
        lights: vec![DirectionalLight {
            direction_world: t_root_projector.rotation * Vector3::z(),
            intensity: 0.9,
            color: [1.0, 1.0, 1.0],
        }],
        background_rgb: [0.03, 0.03, 0.03],
    };
    let grey = render_grey(&projector, &truth.rig.ir, &t_root_ir, opts.supersample);
    let n_ir = gauss(opts.ir_noise);
    let (w, h) = (truth.rig.ir.width(), truth.rig.ir.height());
    let mut ir = GrayImage::new(w, h);
    for (i, px) in ir.pixels_mut().enumerate() {
        let v = grey[i].clamp(0.0, 1.0) as f64 * 255.0 + n_ir.sample(&mut rng);
        *px = Luma([v.round().clamp(0.0, 255.0) as u8]);
    }

    let n_enc = gauss(opts.encoder_noise_rad);
    let q_measured = q.iter().map(|v| v + n_enc.sample(&mut rng)).collect();
    Ok(CalibCapture { q_true: q.clone(), q_measured, rgb, ir, t_root_ir, t_root_rgb, t_root_target })
}
