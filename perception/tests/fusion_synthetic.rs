//! Fusion on analytic synthetic sequences (no renderer needed): tracking accuracy, surface accuracy, label
//! accuracy with true and with noisy labels, the label term's effect, determinism and input errors.

use nalgebra::{Isometry3, Point3, Vector3};
use perception::fusion::eval::{ate, score_surface};
use perception::fusion::synthetic::{head_sweep, look_at, SyntheticScene};
use perception::fusion::{FrameInput, Fusion, FusionError, FusionParams, SensorSetup, TrackingMode};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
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
    run_with_failure(frames, rig, params, label_flip, seed, None)
}

/// [`run`], with a frame of all-invalid depth fed after frame `fail_after` (it must fail with
/// [`FusionError::NoValidDepth`]).
fn run_with_failure(
    frames: &[Frame],
    rig: &Kinect1Rig,
    params: FusionParams,
    label_flip: f64,
    seed: u64,
    fail_after: Option<usize>,
) -> Run {
    let invalid = DepthImage::new(rig.ir.intrinsics.width, rig.ir.intrinsics.height);
    let mut fusion = Fusion::new(&SensorSetup::kinect(rig), params).unwrap();
    fusion.set_initial_pose(frames[0].truth);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for (k, f) in frames.iter().enumerate() {
        let labels =
            if label_flip > 0.0 { flip_labels(&f.labels, label_flip, &mut rng) } else { f.labels.clone() };
        let input = FrameInput {
            index: k as u64,
            time_s: k as f64 / 30.0,
            depth: &f.depth,
            depth_scale_m: 0.001,
            rgb: Some(&f.rgb),
            labels: Some(&labels),
            t_world_prior: None,
        };
        fusion.process(&input).unwrap();
        if fail_after == Some(k) {
            let bad = FrameInput { depth: &invalid, ..input };
            assert!(matches!(fusion.process(&bad), Err(FusionError::NoValidDepth { .. })));
        }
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
fn label_histograms_resist_ten_percent_random_flips() {
    let rig = half_rig();
    let scene = SyntheticScene::tabletop(10, 5);
    let poses = head_sweep(30, Point3::new(0.05, 0.1, 1.45), 0.25);
    let frames = render(&scene, &rig, &poses, 1.42e-3, 21);
    let r = run(&frames, &rig, FusionParams::default(), 0.10, 3);
    let s = score_surface(r.fusion.map().surfels(), 10.0, |p| scene.nearest_surface(p));
    println!("10% flips: ATE {:.2} mm, {s:?}", r.ate_mm);
    // Each frame's labels are 90% right; the fused ones must be far better.
    assert!(s.label_accuracy >= 0.98, "{s:?}");
    assert!(r.ate_mm < 5.0);
}

/// A flat table seen from above with flat, labelled mats on it (0.02 mm thick: invisible in 1 mm depth steps), the
/// camera sliding sideways: point-to-plane ICP cannot see the slide, the label term can.
#[test]
fn label_term_beats_plain_icp_where_geometry_is_ambiguous() {
    use perception::fusion::synthetic::{Primitive, Shape};
    let rig = half_rig();
    let mut primitives = vec![Primitive {
        shape: Shape::Cuboid([2.0, 2.0, 0.02]),
        pose: Isometry3::translation(0.75, 0.0, 0.70),
        label: 0,
        color: [200, 180, 140],
        checker_m: 0.0,
    }];
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for k in 0..14 {
        let h = [rng.random_range(0.03..0.08), rng.random_range(0.03..0.08), 1e-5];
        primitives.push(Primitive {
            shape: Shape::Cuboid(h),
            pose: Isometry3::new(
                Vector3::new(rng.random_range(0.45..1.05), rng.random_range(-0.45..0.45), 0.72 + h[2]),
                Vector3::new(0.0, 0.0, rng.random_range(-1.5..1.5)),
            ),
            label: 1 + (k % 4) as u8,
            color: [200, 180, 140],
            checker_m: 0.0,
        });
    }
    let scene = SyntheticScene { primitives };
    let poses: Vec<Isometry3<f64>> = (0..30)
        .map(|k| {
            let y = -0.08 + 0.005 * k as f64;
            look_at(Point3::new(0.6, y, 1.55), Point3::new(0.75, y + 1e-4, 0.72))
        })
        .collect();
    let frames = render(&scene, &rig, &poses, 1.42e-3, 31);
    let icp = run(&frames, &rig, FusionParams { mode: TrackingMode::Icp, ..FusionParams::default() }, 0.0, 1);
    let label =
        run(&frames, &rig, FusionParams { mode: TrackingMode::IcpLabel, ..FusionParams::default() }, 0.0, 1);
    println!("flat table: ATE icp {:.2} mm, icp+label {:.2} mm", icp.ate_mm, label.ate_mm);
    assert!(label.ate_mm < 5.0, "icp+label ATE {} mm", label.ate_mm);
    assert!(label.ate_mm * 3.0 < icp.ate_mm, "icp {} mm vs icp+label {} mm", icp.ate_mm, label.ate_mm);
}

#[test]
fn kinematic_prior_carries_tracking_over_large_motions() {
    use perception::fusion::InitMode;
    let rig = half_rig();
    let scene = SyntheticScene::tabletop(10, 8);
    // 12 frames with 6 cm and ~3 degrees between them: beyond what constant-position tracking recovers.
    let poses = head_sweep(12, Point3::new(0.05, 0.1, 1.45), 0.3);
    let frames = render(&scene, &rig, &poses, 1.42e-3, 41);
    // A prior with a constant hand-eye bias (2 cm, 1 degree): the relative motion is right, the pose is not.
    let bias = Isometry3::new(Vector3::new(0.02, -0.01, 0.005), Vector3::new(0.0, 0.017, 0.0));
    let mut fusion = Fusion::new(
        &SensorSetup::kinect(&rig),
        FusionParams { init: InitMode::PriorMotion, ..FusionParams::default() },
    )
    .unwrap();
    fusion.set_initial_pose(frames[0].truth);
    for (k, f) in frames.iter().enumerate() {
        let prior = f.truth * bias;
        fusion
            .process(&FrameInput {
                index: k as u64,
                time_s: k as f64,
                depth: &f.depth,
                depth_scale_m: 0.001,
                rgb: Some(&f.rgb),
                labels: Some(&f.labels),
                t_world_prior: Some(prior),
            })
            .unwrap();
    }
    let est: Vec<Isometry3<f64>> = fusion.trajectory().iter().map(|t| t.1).collect();
    let truth: Vec<Isometry3<f64>> = frames.iter().map(|f| f.truth).collect();
    let with_prior = ate(&est, &truth, false).unwrap().rmse_m * 1e3;
    let without = run(&frames, &rig, FusionParams::default(), 0.0, 1).ate_mm;
    println!("large motion: ATE with kinematic prior {with_prior:.2} mm, without {without:.2} mm");
    assert!(with_prior < 5.0, "{with_prior} mm");
    assert!(without > 2.0 * with_prior);
}

#[test]
fn same_input_same_map_and_trajectory() {
    let rig = half_rig();
    let scene = SyntheticScene::tabletop(6, 9);
    let poses = head_sweep(8, Point3::new(0.05, 0.1, 1.45), 0.2);
    let frames = render(&scene, &rig, &poses, 1.42e-3, 51);
    let a = run(&frames, &rig, FusionParams::default(), 0.1, 7);
    let b = run(&frames, &rig, FusionParams::default(), 0.1, 7);
    assert_eq!(a.fusion.trajectory(), b.fusion.trajectory());
    let (sa, sb) = (a.fusion.map().surfels(), b.fusion.map().surfels());
    assert_eq!(sa.len(), sb.len());
    // Parallel sums may associate differently between runs; the results must still agree to float noise.
    for (x, y) in sa.iter().zip(sb) {
        assert_eq!(x.label, y.label);
        for k in 0..3 {
            assert!((x.position[k] - y.position[k]).abs() < 1e-5);
        }
    }
}

#[test]
fn bad_frames_give_clear_errors() {
    let rig = half_rig();
    let mut fusion = Fusion::new(&SensorSetup::kinect(&rig), FusionParams::default()).unwrap();
    let input = |depth| FrameInput {
        index: 3,
        time_s: 0.0,
        depth,
        depth_scale_m: 0.001,
        rgb: None,
        labels: None,
        t_world_prior: None,
    };
    let empty = DepthImage::new(0, 0);
    assert!(matches!(fusion.process(&input(&empty)), Err(FusionError::EmptyFrame)));
    let invalid = DepthImage::new(320, 240);
    let e = fusion.process(&input(&invalid)).unwrap_err();
    assert!(matches!(e, FusionError::NoValidDepth { index: 3, .. }), "{e}");
    let saturated = DepthImage::from_pixel(320, 240, image::Luma([u16::MAX]));
    assert!(matches!(fusion.process(&input(&saturated)), Err(FusionError::NoValidDepth { .. })));
    let wrong = DepthImage::from_pixel(640, 480, image::Luma([1000]));
    let e = fusion.process(&input(&wrong)).unwrap_err().to_string();
    assert!(e.contains("depth image is 640x480") && e.contains("320x240"), "{e}");
    let ok = DepthImage::from_pixel(320, 240, image::Luma([1000]));
    let labels = image::GrayImage::new(640, 480);
    let e = fusion.process(&FrameInput { labels: Some(&labels), ..input(&ok) }).unwrap_err().to_string();
    assert!(e.contains("label image"), "{e}");
    assert_eq!(fusion.frames(), 0, "failed frames leave the pipeline untouched");
    assert!(fusion.process(&input(&ok)).is_ok());
    let bad = FusionParams { icp_weight: -1.0, ..FusionParams::default() };
    assert!(Fusion::new(&SensorSetup::kinect(&rig), bad).unwrap_err().to_string().contains("icp_weight"));
}

#[test]
fn a_failed_frame_in_a_sequence_changes_nothing() {
    // A frame that fails (here: no valid depth, found after the frame's buffers were partly rewritten) must
    // leave the map, the pose and the predicted view as they were.
    let rig = half_rig();
    let scene = SyntheticScene::tabletop(6, 9);
    let poses = head_sweep(6, Point3::new(0.05, 0.1, 1.45), 0.2);
    let frames = render(&scene, &rig, &poses, 1.42e-3, 52);
    let params = FusionParams { mode: TrackingMode::IcpLabel, ..FusionParams::default() };
    let clean = run_with_failure(&frames, &rig, params.clone(), 0.0, 1, None).fusion;
    let interrupted = run_with_failure(&frames, &rig, params, 0.0, 1, Some(2)).fusion;
    assert_eq!(clean.trajectory(), interrupted.trajectory());
    assert_eq!(clean.map().surfels(), interrupted.map().surfels());
    assert_eq!(interrupted.frames(), frames.len() as u32);
}
