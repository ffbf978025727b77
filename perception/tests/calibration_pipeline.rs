//! End-to-end calibration from rendered images: pose set, rendering, detection, joint fit.

mod calibration_sim;

use calibration_sim::{nominal_params, pose_error, rms, simulate, true_params};
use perception::calibration::{fit, CameraId, FitOptions};

#[test]
fn probe() {
    let t0 = std::time::Instant::now();
    let run = simulate(std::env::var("NPOSES").map(|v| v.parse().unwrap()).unwrap_or(12), 1, 0.3);
    eprintln!("sim {:?}", t0.elapsed());
    for cam in CameraId::ALL {
        let k = cam.index();
        eprintln!(
            "{}: images {} corners {}/{} err rms {:.3} max {:.3} bias {:?}",
            cam.name(),
            run.detected_images[k],
            run.corners_found[k].0,
            run.corners_found[k].1,
            rms(&run.corner_errors[k]),
            run.corner_errors[k].iter().cloned().fold(0.0, f64::max),
            run.corner_bias[k]
        );
    }
    let t0 = std::time::Instant::now();
    let init = nominal_params(&run.tree, &run.design);
    let (p, rep) = fit(&run.tree, &run.target, &run.data, init, &FitOptions::default()).unwrap();
    eprintln!("fit {:?} {:?}", t0.elapsed(), rep);
    let t = true_params(&run.truth);
    eprintln!("ir est {:?}\nir tru {:?}", p.ir, t.ir);
    eprintln!("rgb est {:?}\nrgb tru {:?}", p.rgb, t.rgb);
    eprintln!(
        "tilt_ir err {:?} tilt_rgb {:?} target {:?}",
        pose_error(&p.t_tilt_ir, &t.t_tilt_ir),
        pose_error(&p.t_tilt_rgb, &t.t_tilt_rgb),
        pose_error(&p.t_flange_target, &t.t_flange_target)
    );
}
