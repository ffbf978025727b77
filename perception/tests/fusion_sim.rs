//! Fusion on sequences rendered by the simulator (the oil-change scene, the Kinect1 noise model, the head
//! sweeping over the table): ATE, surface error against the true meshes, label accuracy with true labels
//! (an oracle standing in for the segmenter) registered through the nominal rig while the frames come from a
//! perturbed "true" device.

use nalgebra::Isometry3;
use perception::fusion::eval::{ate, score_surface, MeshTruth};
use perception::fusion::{FrameInput, Fusion, FusionParams, InitMode, SensorSetup, Surfel};
use robots::models::{system, SystemModel};
use robots::sensor::{Frame, FrameTruth};
use robots::Kinect1Rig;
use scenes::scene::Scene;
use sim::kinect::{Kinect1Sim, NoiseParams};
use sim::render::RenderScene;

/// Scales a camera to `1/f` of its resolution.
fn scaled(rig: &Kinect1Rig, f: f64) -> Kinect1Rig {
    let mut rig = *rig;
    for c in [&mut rig.ir, &mut rig.rgb] {
        let i = &mut c.intrinsics;
        i.width = (i.width as f64 / f) as u32;
        i.height = (i.height as f64 / f) as u32;
        i.fx /= f;
        i.fy /= f;
        i.cx = (i.cx + 0.5) / f - 0.5;
        i.cy = (i.cy + 0.5) / f - 0.5;
    }
    rig
}

struct Sequence {
    frames: Vec<(Frame, FrameTruth)>,
    priors: Vec<Isometry3<f64>>,
    render: RenderScene,
}

fn render_sequence(n: usize, scale: f64, seed: u64) -> Sequence {
    let scene = Scene::resolve("oil_change").expect("builtin scene");
    let inst = scene.instantiate(seed).expect("scene instantiates");
    let sys: SystemModel = system();
    let true_rig = scaled(&Kinect1Rig::nominal().perturbed(seed), scale);
    let kinect = Kinect1Sim::new(true_rig, NoiseParams::default(), seed);
    let head = inst.camera_trajectory.head_poses();
    let head = if head.is_empty() { vec![(inst.robot.head_pan, inst.robot.head_tilt)] } else { head };
    let arm = inst.robot.arm_q.unwrap_or([0.0, 0.6, 0.0, -1.6, 0.0, 0.9, 0.0]);
    let q0 = SystemModel::compose_q([head[0].0, head[0].1], &arm, 0.08);
    let mut render = RenderScene::from_instance(&inst, &sys, &q0);
    let (mut frames, mut priors) = (Vec::new(), Vec::new());
    for i in 0..n {
        // Walk the head trajectory so that `n` frames cover it once.
        let (pan, tilt) = head[(i * head.len()) / n.max(1)];
        let q = SystemModel::compose_q([pan, tilt], &arm, 0.08);
        render.set_robot(&sys, &inst.robot.t_world_base, &q);
        let pose = inst.robot.t_world_base * sys.tree.link_pose(&q, sys.links.kinect_ir);
        let joints = robots::sensor::JointState {
            names: vec!["head_pan".into(), "head_tilt".into()],
            positions: vec![pan, tilt],
        };
        frames.push(kinect.capture(&render, &pose, i as u64, i as f64 / 30.0, joints));
        priors.push(pose);
    }
    Sequence { frames, priors, render }
}

fn table_region(s: &Surfel) -> bool {
    let p = s.position;
    (0.35..1.15).contains(&p[0]) && (-0.6..0.6).contains(&p[1]) && (0.70..1.3).contains(&p[2])
}

/// What one run over a sequence gave.
struct Scored {
    ate: perception::fusion::eval::AteReport,
    surface: perception::fusion::eval::SurfaceScore,
    surfels: usize,
    stable: usize,
    peak_surfels: usize,
}

fn run_and_score(seq: &Sequence, nominal: &Kinect1Rig, params: FusionParams) -> Scored {
    let threshold = params.confidence_threshold;
    let mut fusion = Fusion::new(&SensorSetup::kinect(nominal), params).unwrap();
    fusion.set_initial_pose(seq.frames[0].1.t_world_ir);
    let mut peak_surfels = 0;
    for (k, (frame, truth)) in seq.frames.iter().enumerate() {
        let r = fusion
            .process(&FrameInput {
                index: frame.index,
                time_s: frame.time_s,
                depth: &frame.depth_mm,
                depth_scale_m: 0.001,
                rgb: Some(&frame.rgb),
                labels: Some(&truth.labels_rgb),
                t_world_prior: Some(seq.priors[k]),
            })
            .unwrap();
        peak_surfels = peak_surfels.max(r.surfels);
    }
    let est: Vec<Isometry3<f64>> = fusion.trajectory().iter().map(|t| t.1).collect();
    let reference: Vec<Isometry3<f64>> = seq.frames.iter().map(|f| f.1.t_world_ir).collect();
    let ate = ate(&est, &reference, false).unwrap();
    let meshes: Vec<(scenes::TriMesh, u8)> = seq
        .render
        .items
        .iter()
        .filter(|it| {
            let Some(b) = it.mesh.transformed(&it.t_world_item).aabb() else { return false };
            b.0.x < 1.2 && b.1.x > 0.3 && b.0.y < 0.7 && b.1.y > -0.7 && b.1.z > 0.6 && b.0.z < 1.4
        })
        .map(|it| (it.mesh.transformed(&it.t_world_item), it.class_id))
        .collect();
    let truth = MeshTruth::new(&meshes, 0.002, 1);
    let surfels: Vec<Surfel> = fusion.map().surfels().iter().filter(|s| table_region(s)).copied().collect();
    let surface = score_surface(&surfels, threshold, |p| truth.nearest(p));
    Scored {
        ate,
        surface,
        surfels: fusion.map().len(),
        stable: fusion.map().count_stable(threshold),
        peak_surfels,
    }
}

/// The 300-frame head sweep over the oil-change scene at 320x240 (the full-resolution run is the
/// ignored test below): no drift beyond the ATE bound over the whole sweep, an accurate surface and labels,
/// and a map that stays bounded (unstable surfels removed, no duplicates piling up).
#[test]
fn oil_change_300_frames_bounded_map_and_no_drift() {
    let seq = render_sequence(300, 2.0, 3);
    let params = FusionParams { init: InitMode::PriorMotion, ..FusionParams::default() };
    // The true rig (an oracle calibration): what fusion itself achieves.
    let r = run_and_score(&seq, &seq.frames[0].1.rig, params);
    println!(
        "oil_change 300 frames 320x240, true rig (oracle): ATE {:.2} mm (max {:.2} mm), {} surfels ({} stable, \
         peak {}), {:?}",
        r.ate.rmse_m * 1e3,
        r.ate.max_m * 1e3,
        r.surfels,
        r.stable,
        r.peak_surfels,
        r.surface
    );
    assert!(r.ate.rmse_m <= 5e-3, "ATE {:?}", r.ate);
    assert!(r.ate.max_m <= 10e-3, "drift: {:?}", r.ate);
    assert!(r.surface.median_mm <= 2.0, "{:?}", r.surface);
    assert!(r.surface.label_accuracy >= 0.97, "{:?}", r.surface);
    // A quarter of the full-resolution bound (150k-300k surfels for the tabletop at 640x480).
    assert!(r.peak_surfels <= 75_000, "map grew to {} surfels", r.peak_surfels);
    assert!(r.stable >= 30_000 && r.stable * 10 >= r.surfels * 7, "{} stable of {}", r.stable, r.surfels);
}

/// The full-size check: 300 frames at 640x480, and the nominal rig beside the true one (slow in a
/// test build: `cargo test --release -p perception --test fusion_sim -- --ignored --nocapture`).
#[test]
#[ignore]
fn oil_change_300_frames_full_resolution() {
    let seq = render_sequence(300, 1.0, 5);
    let params = FusionParams { init: InitMode::PriorMotion, ..FusionParams::default() };
    // Labels and colour registered with the nominal rig while the frames come from the perturbed device: the
    // calibration error (focal lengths up to 8 px off) scales the reconstruction by up to 0.7 %.
    let n = run_and_score(&seq, &Kinect1Rig::nominal(), params.clone());
    println!(
        "oil_change 300 frames 640x480, nominal rig: ATE {:.2} mm, {} surfels ({} stable), {:?}",
        n.ate.rmse_m * 1e3,
        n.surfels,
        n.stable,
        n.surface
    );
    let r = run_and_score(&seq, &seq.frames[0].1.rig, params);
    println!(
        "oil_change 300 frames 640x480, true rig (oracle): ATE {:.2} mm (max {:.2} mm), {} surfels ({} stable, \
         peak {}), {:?}",
        r.ate.rmse_m * 1e3,
        r.ate.max_m * 1e3,
        r.surfels,
        r.stable,
        r.peak_surfels,
        r.surface
    );
    assert!(r.ate.rmse_m <= 5e-3, "ATE {:?}", r.ate);
    assert!(r.surface.median_mm <= 2.0, "{:?}", r.surface);
    assert!(r.surface.label_accuracy >= 0.99, "{:?}", r.surface);
    assert!(r.peak_surfels <= 300_000, "map grew to {} surfels", r.peak_surfels);
}
