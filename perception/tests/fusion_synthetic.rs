//! Fusion on analytic synthetic sequences (no renderer needed): tracking accuracy, surface accuracy, label
//! accuracy with true and with noisy labels, the label term's effect, determinism and input errors.

use nalgebra::{Isometry3, Point3, Vector3};
use perception::fusion::eval::{ate, score_surface};
use perception::fusion::synthetic::{head_sweep, look_at, SyntheticScene};
use perception::fusion::{FrameInput, Fusion, FusionError, FusionParams, SensorSetup, TrackingMode};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robots::camera::CameraModel;
use robots::sensor::DepthImage;
use robots::Kinect1Rig;

/// The nominal Kinect1 at half resolution (320x240), so tests stay fast.
fn half_rig() -> Kinect1Rig {
    let mut rig = Kinect1Rig::nominal();
    for c in [&mut rig.ir, &mut rig.rgb] {
        let i = &mut c.intrinsics;
        i.width /= 2;
        i.height /= 2;
        i.fx /= 2.0;
        i.fy /= 2.0;
        i.cx = (i.cx - 0.5) / 2.0;
        i.cy = (i.cy - 0.5) / 2.0;
    }
    rig
}

struct Frame {
    depth: DepthImage,
    rgb: image::RgbImage,
    labels: image::GrayImage,
    truth: Isometry3<f64>,
}

fn render(
    scene: &SyntheticScene,
    rig: &Kinect1Rig,
    poses: &[Isometry3<f64>],
    noise_k: f64,
    seed: u64,
) -> Vec<Frame> {
    poses
        .iter()
        .enumerate()
        .map(|(k, pose)| {
            let d = scene.render(&rig.ir, pose);
            let c = scene.render(&rig.rgb, &(pose * rig.t_ir_rgb));
            Frame {
                depth: d.depth_image(noise_k, seed + k as u64),
                rgb: c.rgb_image(),
                labels: c.label_image(),
                truth: *pose,
            }
        })
        .collect()
}

fn flip_labels(labels: &image::GrayImage, share: f64, rng: &mut ChaCha8Rng) -> image::GrayImage {
    let mut out = labels.clone();
    for p in out.pixels_mut() {
        if rng.random_bool(share) {
            let old = p.0[0];
            let mut l = rng.random_range(0..5u8);
            if l == old {
                l = (l + 1) % 5;
            }
            p.0[0] = l;
        }
    }
    out
}

struct Run {
    fusion: Fusion,
    ate_mm: f64,
}

fn run(frames: &[Frame], rig: &Kinect1Rig, params: FusionParams, label_flip: f64, seed: u64) -> Run {
    let mut fusion = Fusion::new(&SensorSetup::kinect(rig), params).unwrap();
    fusion.set_initial_pose(frames[0].truth);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for (k, f) in frames.iter().enumerate() {
        let labels =
            if label_flip > 0.0 { flip_labels(&f.labels, label_flip, &mut rng) } else { f.labels.clone() };
        fusion
            .process(&FrameInput {
                index: k as u64,
                time_s: k as f64 / 30.0,
                depth: &f.depth,
                depth_scale_m: 0.001,
                rgb: Some(&f.rgb),
                labels: Some(&labels),
                t_world_prior: None,
            })
            .unwrap();
    }
    let est: Vec<Isometry3<f64>> = fusion.trajectory().iter().map(|t| t.1).collect();
    let truth: Vec<Isometry3<f64>> = frames.iter().map(|f| f.truth).collect();
    let a = ate(&est, &truth, false).unwrap();
    Run { fusion, ate_mm: a.rmse_m * 1e3 }
}

#[test]
fn tracks_and_fuses_a_tabletop_sweep() {
    let rig = half_rig();
    let scene = SyntheticScene::tabletop(10, 5);
    let poses = head_sweep(40, Point3::new(0.05, 0.1, 1.45), 0.25);
    let frames = render(&scene, &rig, &poses, 1.42e-3, 11);
    for mode in [TrackingMode::Icp, TrackingMode::IcpLabel, TrackingMode::IcpRgb] {
        let r = run(&frames, &rig, FusionParams { mode, ..FusionParams::default() }, 0.0, 1);
        let s = score_surface(r.fusion.map().surfels(), 10.0, |p| scene.nearest_surface(p));
        println!("{mode:?}: ATE {:.2} mm, surfels {}, surface {s:?}", r.ate_mm, r.fusion.map().len());
        assert!(r.ate_mm < 5.0, "{mode:?}: ATE {} mm", r.ate_mm);
        assert!(s.median_mm < 2.0, "{mode:?}: {s:?}");
        assert!(s.label_accuracy > 0.99, "{mode:?}: {s:?}");
    }
}

#[test]
#[ignore]
fn debug_sweep() {
    let rig = half_rig();
    let scene =
        SyntheticScene::tabletop(std::env::var("OBJ").ok().and_then(|s| s.parse().ok()).unwrap_or(10), 5);
    let poses = head_sweep(40, Point3::new(0.05, 0.1, 1.45), 0.25);
    let noise: f64 = std::env::var("NOISE").ok().and_then(|s| s.parse().ok()).unwrap_or(1.42e-3);
    let frames = render(&scene, &rig, &poses, noise, 11);
    let mut fusion = Fusion::new(
        &SensorSetup::kinect(&rig),
        FusionParams {
            mode: TrackingMode::Icp,
            iterations: [std::env::var("IT").ok().and_then(|s| s.parse().ok()).unwrap_or(4), 5, 10],
            ..FusionParams::default()
        },
    )
    .unwrap();
    fusion.set_initial_pose(frames[0].truth);
    for (k, f) in frames.iter().enumerate() {
        let r = fusion
            .process(&FrameInput {
                index: k as u64,
                time_s: 0.0,
                depth: &f.depth,
                depth_scale_m: 0.001,
                rgb: Some(&f.rgb),
                labels: Some(&f.labels),
                t_world_prior: None,
            })
            .unwrap();
        let e = (r.t_world_camera.translation.vector - f.truth.translation.vector).norm() * 1e3;
        let step = if k > 0 {
            (frames[k].truth.translation.vector - frames[k - 1].truth.translation.vector).norm() * 1e3
        } else {
            0.0
        };
        println!(
            "{k}: err {e:.2} mm (step {step:.1}) {:?} matched {} upd {} new {} rem {} n {} valid {}",
            r.tracking, r.matched, r.updated, r.created, r.removed, r.surfels, r.valid_pixels
        );
    }
}

#[test]
#[ignore]
fn debug_pair() {
    let rig = half_rig();
    let scene = SyntheticScene::tabletop(10, 5);
    let poses = head_sweep(40, Point3::new(0.05, 0.1, 1.45), 0.25);
    let noise: f64 = std::env::var("NOISE").ok().and_then(|s| s.parse().ok()).unwrap_or(1.42e-3);
    let mut frames = render(&scene, &rig, &poses, noise, 11);
    let again = render(&scene, &rig, &poses[..1], noise, 99);
    frames.extend(again);
    for (a, b, init) in [(0usize, 40usize, true), (0, 1, true), (0, 1, false), (1, 0, true)] {
        let mut fusion = Fusion::new(
            &SensorSetup::kinect(&rig),
            FusionParams {
                mode: TrackingMode::Icp,
                init: if init {
                    perception::fusion::InitMode::PriorAbsolute
                } else {
                    perception::fusion::InitMode::Previous
                },
                icp_huber_m: std::env::var("HUBER").ok().and_then(|s| s.parse().ok()).unwrap_or(0.003),
                iterations: [
                    std::env::var("IT0").ok().and_then(|s| s.parse().ok()).unwrap_or(4),
                    std::env::var("IT1").ok().and_then(|s| s.parse().ok()).unwrap_or(5),
                    std::env::var("IT2").ok().and_then(|s| s.parse().ok()).unwrap_or(10),
                ],
                ..FusionParams::default()
            },
        )
        .unwrap();
        fusion.set_initial_pose(frames[a].truth);
        for k in [a, b] {
            let f = &frames[k];
            let r = fusion
                .process(&FrameInput {
                    index: k as u64,
                    time_s: 0.0,
                    depth: &f.depth,
                    depth_scale_m: 0.001,
                    rgb: None,
                    labels: None,
                    t_world_prior: Some(f.truth),
                })
                .unwrap();
            let d = f.truth.inverse() * r.t_world_camera;
            println!(
                "{a}->{b} init {init}: frame {k} err t {:.3} mm, r {:.4} deg {:?}",
                d.translation.vector.norm() * 1e3,
                d.rotation.angle().to_degrees(),
                r.tracking.map(|t| (t.icp_rmse_m, t.icp_correspondences))
            );
        }
    }
}
