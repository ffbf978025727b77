//! Tracking on real Kinect v1 frames: the 50 7-Scenes frames in `../shared/data/7scenes-50` (outside the
//! project, hence ignored by default: `cargo test --release -p perception --test fusion_real -- --ignored`).

use std::path::PathBuf;

use nalgebra::Isometry3;
use perception::fusion::eval::ate;
use perception::fusion::io::{Sequence, SevenScenesSequence};
use perception::fusion::{Fusion, FusionParams, TrackingMode};

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/7scenes-50/rgbd-frames")
}

#[test]
#[ignore]
fn seven_scenes_50_frames_track_against_reference_poses() {
    let seq = SevenScenesSequence::open(&data_dir()).expect("7-Scenes frames present");
    assert_eq!(seq.len(), 50);
    let mut fusion =
        Fusion::new(&seq.setup(), FusionParams { mode: TrackingMode::Icp, ..FusionParams::default() })
            .unwrap();
    let (mut est, mut reference, mut ms) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..seq.len() {
        let f = seq.read(i).unwrap();
        let truth = f.t_world_camera_truth.expect("7-Scenes has poses");
        if i == 0 {
            fusion.set_initial_pose(truth);
        }
        let r = fusion.process(&f.input()).unwrap();
        est.push(r.t_world_camera);
        reference.push(truth);
        ms.push(r.times.total_ms);
        if i % 10 == 1 {
            println!(
                "frame {i}: {:?} surfels {} created {} updated {} removed {}",
                r.times, r.surfels, r.created, r.updated, r.removed
            );
        }
    }
    let raw = ate(&est, &reference, false).unwrap();
    let aligned = ate(&est, &reference, true).unwrap();
    let mean_ms = ms[1..].iter().sum::<f64>() / (ms.len() - 1) as f64;
    println!(
        "7-Scenes 50 frames: ATE {:.2} mm (anchored), {:.2} mm aligned, rot {:.3} deg; {:.1} ms/frame; {} surfels",
        raw.rmse_m * 1e3,
        aligned.rmse_m * 1e3,
        raw.rot_rmse_deg,
        mean_ms,
        fusion.map().len()
    );
    let _: &[Isometry3<f64>] = &est;
    // The reference poses are KinectFusion's own estimates, good to about a centimetre.
    assert!(raw.rmse_m < 0.03, "{raw:?}");
}
