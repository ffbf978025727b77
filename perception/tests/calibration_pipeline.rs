//! End-to-end calibration from rendered images: automatic pose set, RGB + IR rendering with the true
//! (perturbed) Kinect, ChArUco detection, 0.3 px extra corner noise, joint fit from the nominal guess.

mod calibration_sim;

use calibration_sim::{export_corners, intrinsic_error, pose_error, rms, setup, summary};
use perception::calibration::{draw_overlay, fit, CalibrationFile, CameraId, FitOptions, OverlayInput};

/// Corner noise added to every detection (px per axis), the issue's setting.
const NOISE_PX: f64 = 0.3;

#[test]
fn rendered_images_calibrate_both_cameras_and_mounts() {
    let s = setup(1);
    let poses = s.plan(40, 11);
    let run = s.rendered(&poses, NOISE_PX, 2, 21);
    let truth = s.truth_params();
    for cam in CameraId::ALL {
        let k = cam.index();
        let e = &run.corner_errors[k];
        eprintln!(
            "{}: detected in {}/{} images, {:.1}% of visible corners, error rms {:.3} px, max {:.3} px, bias ({:+.4}, {:+.4})",
            cam.name(),
            run.detected_images[k],
            poses.len(),
            100.0 * run.corner_rate(k),
            rms(e),
            e.iter().cloned().fold(0.0, f64::max),
            run.corner_bias[k].x,
            run.corner_bias[k].y
        );
        assert!(run.detected_images[k] as f64 >= 0.9 * poses.len() as f64, "{} detection rate", cam.name());
        assert!(run.corner_rate(k) > 0.85, "{} corner rate {}", cam.name(), run.corner_rate(k));
        assert!(rms(e) < 0.45, "{} corner error rms {}", cam.name(), rms(e));
        // Integer pixel centres on both sides: no half-pixel offset.
        assert!(run.corner_bias[k].norm() < 0.05, "{} corner bias {:?}", cam.name(), run.corner_bias[k]);
    }

    let nominal = s.nominal();
    let (est, report) = fit(&s.tree, &s.target, &run.data, nominal, &FitOptions::default()).unwrap();
    eprintln!("report: {report:?}");
    eprintln!("nominal: {}", summary(&nominal, &truth));
    eprintln!("fit:     {}", summary(&est, &truth));
    assert!(report.converged, "{}", report.termination);
    for cam in CameraId::ALL {
        let st = &report.stats[cam.index()];
        assert!(st.mean_px <= 0.5, "{} mean residual {}", cam.name(), st.mean_px);
        let (e, t, n) = (est.camera(cam), truth.camera(cam), nominal.camera(cam));
        // 40 poses: about 1/6 of the 480-image run's data, so the bound is wider than its 0.5 px.
        assert!(intrinsic_error(e, t) < 1.5, "{} f/c error {}", cam.name(), intrinsic_error(e, t));
        assert!(
            intrinsic_error(e, t) < 0.5 * intrinsic_error(n, t),
            "{}: no better than nominal",
            cam.name()
        );
        let (deg, mm) = pose_error(est.t_tilt_camera(cam), truth.t_tilt_camera(cam));
        assert!(deg < 0.15 && mm < 1.5, "{} mount error {deg} deg {mm} mm", cam.name());
    }
    let (deg, mm) = pose_error(&est.t_flange_target, &truth.t_flange_target);
    assert!(deg < 0.1 && mm < 1.0, "target mount error {deg} deg {mm} mm");

    // The file round-trips and the overlay draws.
    let dir = std::env::temp_dir().join(format!("calib_pipeline_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("calib.toml");
    CalibrationFile::from_fit(&est, &report, &s.target).save(&path).unwrap();
    let back = CalibrationFile::load(&path).unwrap();
    assert_eq!(back.params.ir, est.ir);
    assert!(pose_error(&back.params.t_tilt_rgb, &est.t_tilt_rgb).1 < 1e-9);
    let cap = &run.captures[0];
    let img = draw_overlay(&OverlayInput {
        image: &cap.rgb,
        camera: est.rgb,
        t_root_camera: back.t_root_camera(&s.tree, &cap.q_measured, CameraId::Rgb).unwrap(),
        tree: &s.tree,
        q: &cap.q_measured,
        target: &s.target,
        t_flange_target: est.t_flange_target,
        detected: &[],
    })
    .unwrap();
    assert_ne!(img, cap.rgb, "the overlay draws something");
    if let Ok(p) = std::env::var("CALIB_EXPORT") {
        export_corners(std::path::Path::new(&p), &s, &run.data);
    }
}

/// The issue's full-size run: 240 poses = 480 images (240 RGB + 240 IR), 0.3 px corner noise. About a
/// minute in release. `CALIB_EXPORT=corners.json` also writes the corners for the OpenCV comparison
/// (`python perception/tests/calibration_opencv.py corners.json`).
#[test]
#[ignore]
fn full_480_image_run_meets_the_issue_bars() {
    let s = setup(1);
    let poses = s.plan(240, 12);
    let depths: Vec<f64> = poses.iter().map(|p| p.depth_m).collect();
    let tilts: Vec<f64> = poses.iter().map(|p| p.tilt_rad.to_degrees()).collect();
    eprintln!(
        "poses: depth {:.2}..{:.2} m, tilt {:.1}..{:.1} deg",
        depths.iter().cloned().fold(f64::MAX, f64::min),
        depths.iter().cloned().fold(0.0, f64::max),
        tilts.iter().cloned().fold(f64::MAX, f64::min),
        tilts.iter().cloned().fold(0.0, f64::max)
    );
    let run = s.rendered(&poses, NOISE_PX, 3, 22);
    let truth = s.truth_params();
    for cam in CameraId::ALL {
        let k = cam.index();
        let e = &run.corner_errors[k];
        eprintln!(
            "{}: detected in {}/{} images, {:.1}% of visible corners, error rms {:.3} px, max {:.3} px",
            cam.name(),
            run.detected_images[k],
            poses.len(),
            100.0 * run.corner_rate(k),
            rms(e),
            e.iter().cloned().fold(0.0, f64::max)
        );
    }
    if let Ok(p) = std::env::var("CALIB_EXPORT") {
        export_corners(std::path::Path::new(&p), &s, &run.data);
    }
    let nominal = s.nominal();
    for opt in
        [perception::calibration::Optimizer::LevenbergMarquardt, perception::calibration::Optimizer::Lbfgsb]
    {
        let t0 = std::time::Instant::now();
        let opts = FitOptions { optimizer: opt, ..Default::default() };
        let (est, report) = fit(&s.tree, &s.target, &run.data, nominal, &opts).unwrap();
        eprintln!("{opt:?} ({:?}): {report:?}\n  {}", t0.elapsed(), summary(&est, &truth));
        if opt != perception::calibration::Optimizer::LevenbergMarquardt {
            continue;
        }
        for cam in CameraId::ALL {
            let st = &report.stats[cam.index()];
            assert!(st.mean_px <= 0.5, "{} mean residual {}", cam.name(), st.mean_px);
            let err = intrinsic_error(est.camera(cam), truth.camera(cam));
            assert!(err <= 0.5, "{} f/c error {err}", cam.name());
            let (deg, mm) = pose_error(est.t_tilt_camera(cam), truth.t_tilt_camera(cam));
            assert!(deg <= 0.1 && mm <= 1.0, "{} mount error {deg} deg {mm} mm", cam.name());
        }
    }
}
