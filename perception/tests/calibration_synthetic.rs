//! The fit on synthetic corners (true projections + 0.3 px noise, encoder noise on the joint states): the
//! two optimisers, outlier rejection, and degenerate input.

mod calibration_sim;

use calibration_sim::{intrinsic_error, pose_error, setup, summary};
use nalgebra::Vector2;
use perception::calibration::{fit, CalibrationError, CameraId, FitOptions, Optimizer};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn lm_recovers_the_device_from_synthetic_corners() {
    let s = setup(2);
    let poses = s.plan(60, 31);
    let data = s.synthetic(&poses, 0.3, 41);
    let truth = s.truth_params();
    let (est, report) = fit(&s.tree, &s.target, &data, s.nominal(), &FitOptions::default()).unwrap();
    eprintln!("{report:?}\n  {}", summary(&est, &truth));
    assert!(report.converged, "{}", report.termination);
    for cam in CameraId::ALL {
        // Pure 0.3 px noise per axis: the residual norm's mean is 0.3·√(π/2) ≈ 0.376 px.
        let st = &report.stats[cam.index()];
        assert!((st.mean_px - 0.376).abs() < 0.03, "{} mean residual {}", cam.name(), st.mean_px);
        let err = intrinsic_error(est.camera(cam), truth.camera(cam));
        assert!(err < 1.0, "{} f/c error {err}", cam.name());
        let (deg, mm) = pose_error(est.t_tilt_camera(cam), truth.t_tilt_camera(cam));
        assert!(deg < 0.1 && mm < 1.0, "{} mount {deg} deg {mm} mm", cam.name());
    }
    let (deg, mm) = pose_error(&est.t_flange_target, &truth.t_flange_target);
    assert!(deg < 0.05 && mm < 0.5, "target mount {deg} deg {mm} mm");
}

/// LM against L-BFGS-B (bounds around the nominal values, as in the paper) on the same data. L-BFGS-B is
/// slow here (thousands of finite-difference gradients), hence ignored: run with `--ignored`.
#[test]
#[ignore]
fn lm_and_lbfgsb_reach_the_same_minimum() {
    let s = setup(2);
    let poses = s.plan(60, 31);
    let data = s.synthetic(&poses, 0.3, 41);
    let truth = s.truth_params();
    let mut results = Vec::new();
    for optimizer in [Optimizer::LevenbergMarquardt, Optimizer::Lbfgsb] {
        let opts = FitOptions { optimizer, ..Default::default() };
        let t0 = std::time::Instant::now();
        let (est, report) = fit(&s.tree, &s.target, &data, s.nominal(), &opts).unwrap();
        eprintln!("{optimizer:?} in {:?}: {report:?}\n  {}", t0.elapsed(), summary(&est, &truth));
        results.push((est, report));
    }
    let cost = |r: &perception::calibration::FitReport| {
        r.stats.iter().map(|s| s.rms_px.powi(2) * s.corners as f64).sum::<f64>()
    };
    // LM solves the least-squares problem to convergence; L-BFGS-B ends no lower.
    assert!(cost(&results[1].1) >= cost(&results[0].1) * (1.0 - 1e-6));
    for cam in CameraId::ALL {
        let d = intrinsic_error(results[0].0.camera(cam), results[1].0.camera(cam));
        assert!(d < 0.05, "{}: optimisers differ by {d} px", cam.name());
    }
}

#[test]
fn gross_outliers_are_gated_and_do_not_bias_the_fit() {
    let s = setup(3);
    let poses = s.plan(40, 32);
    let mut data = s.synthetic(&poses, 0.3, 42);
    let clean = data.clone();
    // 3 % of the corners moved by 5-30 px (bad sub-pixel refinement, a mis-decoded marker).
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut moved = 0;
    for v in &mut data.views {
        for c in &mut v.corners {
            if rng.random::<f64>() < 0.03 {
                let a = rng.random_range(0.0..std::f64::consts::TAU);
                c.px += Vector2::new(a.cos(), a.sin()) * rng.random_range(5.0..30.0);
                moved += 1;
            }
        }
    }
    let truth = s.truth_params();
    let (est_clean, _) = fit(&s.tree, &s.target, &clean, s.nominal(), &FitOptions::default()).unwrap();
    let (est, report) = fit(&s.tree, &s.target, &data, s.nominal(), &FitOptions::default()).unwrap();
    let rejected: usize = report.stats.iter().map(|s| s.rejected).sum();
    eprintln!("moved {moved}, rejected {rejected}: {}", summary(&est, &truth));
    assert!(
        rejected >= moved * 95 / 100 && rejected <= moved + moved / 2 + 10,
        "moved {moved} rejected {rejected}"
    );
    for cam in CameraId::ALL {
        let d = intrinsic_error(est.camera(cam), est_clean.camera(cam));
        assert!(d < 0.25, "{}: outliers moved f/c by {d} px", cam.name());
    }
    // Without the gate and Huber (one plain least-squares round) the same data is visibly worse.
    let plain = FitOptions { rounds: 1, huber_px: f64::INFINITY, ..Default::default() };
    let (est_plain, _) = fit(&s.tree, &s.target, &data, s.nominal(), &plain).unwrap();
    let worse = CameraId::ALL
        .iter()
        .map(|&c| intrinsic_error(est_plain.camera(c), est_clean.camera(c)))
        .fold(0.0, f64::max);
    eprintln!("plain least squares: f/c moved by up to {worse} px");
    assert!(worse > 1.0, "plain least squares moved only {worse} px");
}

#[test]
fn too_little_data_is_an_error() {
    let s = setup(4);
    let poses = s.plan(2, 33);
    let data = s.synthetic(&poses, 0.3, 43);
    let err = fit(&s.tree, &s.target, &data, s.nominal(), &FitOptions::default()).unwrap_err();
    assert!(matches!(err, CalibrationError::NotEnoughData(_)), "{err}");
    // A joint state of the wrong length names the problem.
    let mut bad = s.synthetic(&s.plan(4, 34), 0.3, 44);
    bad.q_measured[1].pop();
    let err = fit(&s.tree, &s.target, &bad, s.nominal(), &FitOptions::default()).unwrap_err();
    assert!(err.to_string().contains("joint state"), "{err}");
}
