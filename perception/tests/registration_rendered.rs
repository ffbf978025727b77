//! SegICP on rendered noisy Kinect1 frames of seeded oil-change scenes (objects at 0.7-1.5 m on the table,
//! clutter and the arm partly occluding them).
//!
//! Seeds >= 100 move the engine (with its cap), the funnel and the bottle to random places and headings on the
//! table. Accuracy statistics count frames where the object's bounding sphere is inside the image (occlusion by
//! clutter and the arm allowed); views cut by the image border are reported separately.
//!
//! Every test here uses ORACLE segmentation (the frame's true label image) and ORACLE calibration (the frame's
//! true rig, used to register depth into the RGB camera): they measure registration alone.

mod support;

use perception::candidates::{sample_surface, CandidateParams};
use perception::icp::{icp, IcpMethod, IcpParams, IcpTarget, RobustKernel};
use perception::registration::{pose_error, ObjectModel, PoseEstimate, SegIcp};
use rand::SeedableRng;
use scenes::ObjectKind;
use support::{median, oracle_crop, render};

/// A crop with fewer points is "not in view" for these statistics (hidden behind clutter or the arm).
const MIN_VISIBLE_POINTS: usize = 300;

struct Stats {
    trans_mm: Vec<f64>,
    rot_deg: Vec<f64>,
    success: usize,
    tried: usize,
    /// Frames where the object is cut by the image border (not counted above), and their successes.
    truncated: usize,
    truncated_success: usize,
}

fn run_frames(frames: &[(robots::sensor::Frame, robots::sensor::FrameTruth)], kind: &ObjectKind) -> Stats {
    let model = ObjectModel::for_kind(kind, &CandidateParams::default()).unwrap();
    let est = SegIcp::default();
    let mut s =
        Stats { trans_mm: vec![], rot_deg: vec![], success: 0, tried: 0, truncated: 0, truncated_success: 0 };
    for (frame, truth) in frames {
        let (crop, t_true) = oracle_crop(frame, truth, kind);
        let Some(t_true) = t_true else { continue };
        if crop.len() < MIN_VISIBLE_POINTS {
            continue;
        }
        let dist = t_true.translation.vector.norm();
        assert!((0.6..1.6).contains(&dist), "{} at {dist:.2} m, outside the tested range", kind.name());
        let in_view = support::fully_in_view(truth, model.mesh(), &t_true);
        let e = est.estimate(&crop, &model, None).unwrap_or_else(|e| panic!("frame {}: {e}", frame.index));
        let err = pose_error(&e.t_cloud_object, &t_true, &model.symmetry);
        if !in_view {
            s.truncated += 1;
            s.truncated_success += err.success() as usize;
            continue;
        }
        s.tried += 1;
        s.success += err.success() as usize;
        s.trans_mm.push(err.translation_mm);
        s.rot_deg.push(err.rotation_deg);
    }
    s
}

fn check(frames: &[(robots::sensor::Frame, robots::sensor::FrameTruth)], min_rate: f64) {
    for (kind, max_mm, max_deg) in [
        (ObjectKind::Engine, 3.0, 1.0),
        (ObjectKind::Funnel, 5.0, f64::INFINITY),
        (ObjectKind::OilBottle, 5.0, f64::INFINITY),
    ] {
        let s = run_frames(frames, &kind);
        assert!(
            s.tried * 3 >= frames.len(),
            "{} in view in only {} of {} frames",
            kind.name(),
            s.tried,
            frames.len()
        );
        let (mm, deg) = (median(&s.trans_mm), median(&s.rot_deg));
        let rate = s.success as f64 / s.tried as f64;
        println!(
            "{}: {} frames in view, success {:.1} %, median {mm:.2} mm {deg:.2} deg, max {:.1} mm {:.1} deg; \
             cut by the image border (not counted): {} frames, {} successes",
            kind.name(),
            s.tried,
            100.0 * rate,
            s.trans_mm.iter().cloned().fold(0.0, f64::max),
            s.rot_deg.iter().cloned().fold(0.0, f64::max),
            s.truncated,
            s.truncated_success
        );
        assert!(mm < max_mm && deg < max_deg, "{}: median {mm:.2} mm {deg:.2} deg", kind.name());
        assert!(rate >= min_rate, "{}: success {:.1} %", kind.name(), 100.0 * rate);
    }
}

fn frames(seeds: u64, per_seed: usize) -> Vec<(robots::sensor::Frame, robots::sensor::FrameTruth)> {
    (0..seeds).flat_map(|s| render(100 + s, 3, 6, per_seed)).collect()
}

#[test]
fn oracle_labels_and_calibration_meet_the_accuracy_targets_on_40_rendered_frames() {
    check(&frames(10, 4), 0.97);
}

#[test]
#[ignore = "200 rendered frames (~1 min in release): cargo test --release -p perception --test registration_rendered -- --ignored"]
fn oracle_labels_and_calibration_meet_the_accuracy_targets_on_200_rendered_frames() {
    check(&frames(40, 5), 0.99);
}

#[test]
fn ray_cast_candidates_beat_a_full_model_cloud_on_the_funnel() {
    // The paper's figure 5 case: registering the whole model to a partial view is biased by the model points
    // the camera cannot see (the far side of the cone); the visible-side candidate is not. Same ICP, same start,
    // same point count, model -> scene (SegICP's candidate-to-crop direction), point-to-point.
    let kind = ObjectKind::Funnel;
    let model = ObjectModel::for_kind(&kind, &CandidateParams::default()).unwrap();
    let mut cand_err = vec![];
    let mut full_err = vec![];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for (frame, truth) in (0..4).flat_map(|s| render(120 + s, 0, 3, 3)) {
        let (crop, Some(t_true)) = oracle_crop(&frame, &truth, &kind) else { continue };
        if crop.len() < MIN_VISIBLE_POINTS {
            continue;
        }
        // Unoccluded views only (the crop has at least 80 % of the pixels the funnel covers): self-occlusion is
        // the case here; occlusion by clutter hurts both clouds.
        let k = truth.rig.rgb.intrinsics;
        let covered = model.render_from(&t_true, &crop.viewpoint, t_true.translation.z / k.fx).points.len();
        if (crop.len() as f64) < 0.8 * covered as f64
            || !support::fully_in_view(&truth, model.mesh(), &t_true)
        {
            continue;
        }
        let scene = IcpTarget::new(crop.points.clone(), None).unwrap();
        // Start 3 deg / 10 mm off the truth (seeded); the candidate is the surface visible from the camera at
        // that start pose, rendered by perception's rasteriser (what SegICP registers after its coarse stage).
        let init = perception::registration::bench::random_pose(&mut rng, 3.0, 0.01) * t_true;
        let cand_points = model.render_from(&init, &crop.viewpoint, 0.003).points;
        let (full_points, _) = sample_surface(model.mesh(), cand_points.len(), 3);
        let params = IcpParams {
            method: IcpMethod::PointToPoint,
            max_correspondence_m: 0.03,
            max_iterations: 300,
            robust: RobustKernel::None,
            ..IcpParams::default()
        };
        for (points, out) in [(cand_points, &mut cand_err), (full_points, &mut full_err)] {
            let r = icp(&points, &scene, &init, &params).unwrap();
            let e = pose_error(&r.t_target_source, &t_true, &model.symmetry);
            println!(
                "init {:?} -> {e:?} ({} pts, {} iters)",
                pose_error(&init, &t_true, &model.symmetry),
                points.len(),
                r.iterations
            );
            out.push(e.translation_mm);
        }
    }
    assert!(cand_err.len() >= 4, "funnel unoccluded in {} frames", cand_err.len());
    let (c, f) = (median(&cand_err), median(&full_err));
    println!("funnel model->scene ICP: candidate {c:.2} mm, full model {f:.2} mm (medians)");
    assert!(c < 5.0 && f > 2.0 * c, "candidate {c:.2} mm vs full model {f:.2} mm");
}

#[test]
fn pruning_on_a_30_frame_sequence_gives_the_same_poses_with_far_fewer_registrations() {
    // Consecutive poses of the head sweep (one scene). Speed is measured in the benchmarks
    // (`registration::bench`, `dsr bench icp`); here the work: candidates registered per frame.
    let frames = render(11, 0, 1, 30);
    let kind = ObjectKind::Engine;
    let model = ObjectModel::for_kind(&kind, &CandidateParams::default()).unwrap();
    let est = SegIcp::default();
    let mut previous: Option<PoseEstimate> = None;
    let (mut tried_full, mut tried_pruned, mut n) = (0, 0, 0);
    let (mut ms_full, mut ms_pruned) = (0.0, 0.0);
    for (frame, truth) in &frames {
        let (crop, Some(t_true)) = oracle_crop(frame, truth, &kind) else { continue };
        if crop.len() < MIN_VISIBLE_POINTS {
            previous = None;
            continue;
        }
        let full = est.estimate(&crop, &model, None).unwrap();
        let pruned = est.estimate(&crop, &model, previous.as_ref()).unwrap();
        let d = pose_error(&pruned.t_cloud_object, &full.t_cloud_object, &model.symmetry);
        assert!(d.translation_mm < 0.5 && d.rotation_deg < 0.2, "frame {}: {d:?}", frame.index);
        assert!(pose_error(&pruned.t_cloud_object, &t_true, &model.symmetry).success());
        tried_full += full.diagnostics.candidates_tried;
        tried_pruned += pruned.diagnostics.candidates_tried;
        ms_full += full.diagnostics.timings.total_ms;
        ms_pruned += pruned.diagnostics.timings.total_ms;
        if std::env::var_os("PRINT_TIMINGS").is_some() {
            println!("full {:?}\npruned {:?}", full.diagnostics.timings, pruned.diagnostics.timings);
        }
        n += 1;
        previous = Some(pruned);
    }
    assert!(n >= 25, "engine in view in {n} of 30 frames");
    println!(
        "pruning: {tried_full} -> {tried_pruned} candidates over {n} frames; {:.1} -> {:.1} ms/frame (not asserted)",
        ms_full / n as f64,
        ms_pruned / n as f64
    );
    assert!(tried_pruned * 2 <= tried_full, "{tried_pruned} vs {tried_full}");
}
