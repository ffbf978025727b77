//! Bad input gets clear errors: images without a target, corrupt image files, calibration files with a
//! missing or impossible field.

use std::path::{Path, PathBuf};

use perception::calibration::detect::detect_file;
use perception::calibration::{
    CalibrationError, CalibrationFile, CalibrationParams, CharucoTarget, CornerDetector, FitReport,
    Optimizer, ResidualStats,
};
use robots::Kinect1Rig;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("calib_errors_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn sample_file_text() -> String {
    let rig = Kinect1Rig::nominal();
    let params = CalibrationParams {
        ir: rig.ir,
        rgb: rig.rgb,
        t_tilt_ir: nalgebra::Isometry3::translation(0.04, -0.03, 0.045),
        t_tilt_rgb: nalgebra::Isometry3::translation(0.04, -0.005, 0.045),
        t_flange_target: nalgebra::Isometry3::translation(0.0, 0.0, 0.15),
    };
    let report = FitReport {
        optimizer: Optimizer::LevenbergMarquardt,
        stats: [ResidualStats::default(); 2],
        initial_rms_px: 1.0,
        evaluations: 1,
        jacobians: 1,
        termination: "test".into(),
        converged: true,
        skipped_images: 0,
    };
    let path = tmp("sample.toml");
    CalibrationFile::from_fit(&params, &report, &CharucoTarget::default()).save(&path).unwrap();
    std::fs::read_to_string(&path).unwrap()
}

fn load_text(text: &str, name: &str) -> Result<perception::calibration::Calibration, CalibrationError> {
    let path = tmp(name);
    std::fs::write(&path, text).unwrap();
    CalibrationFile::load(&path)
}

#[test]
fn an_image_without_a_target_is_skipped_with_a_named_error() {
    let d = CornerDetector::new(&CharucoTarget::default()).unwrap();
    // A textured image with no board: a smooth gradient plus a plain checkerboard without markers.
    let img = image::GrayImage::from_fn(640, 480, |x, y| {
        let checker = ((x / 40 + y / 40) % 2) as u8 * 120;
        image::Luma([60 + checker + (x % 7) as u8])
    });
    let path = tmp("no_target.png");
    img.save(&path).unwrap();
    let err = detect_file(&d, &path).unwrap_err();
    assert!(matches!(err, CalibrationError::NoTarget { .. }), "{err}");
    assert!(err.to_string().contains("no_target.png"), "{err}");
}

#[test]
fn a_corrupt_image_file_names_the_file() {
    let d = CornerDetector::new(&CharucoTarget::default()).unwrap();
    let path = tmp("corrupt.png");
    std::fs::write(&path, b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR garbage").unwrap();
    let err = detect_file(&d, &path).unwrap_err();
    assert!(matches!(err, CalibrationError::Image { .. }), "{err}");
    assert!(err.to_string().contains("corrupt.png"), "{err}");
    let err = detect_file(&d, Path::new("/nonexistent/view_0001.png")).unwrap_err();
    assert!(err.to_string().contains("view_0001.png"), "{err}");
}

#[test]
fn the_calibration_file_round_trips() {
    let text = sample_file_text();
    let cal = load_text(&text, "good.toml").unwrap();
    assert_eq!(cal.params.ir, Kinect1Rig::nominal().ir);
    assert!((cal.params.t_tilt_rgb.translation.vector.y + 0.005).abs() < 1e-12);
    let rig = cal.apply_to_rig(&Kinect1Rig::nominal());
    assert!((rig.t_ir_rgb.translation.vector.y - 0.025).abs() < 1e-12);
}

#[test]
fn a_missing_field_is_named() {
    let text = sample_file_text();
    // Drop the IR focal length fx (the first `fx =` line is in [ir.intrinsics]).
    let i = text.find("\nfx = ").expect("fx line");
    let j = i + 1 + text[i + 1..].find('\n').unwrap();
    let broken = format!("{}{}", &text[..i], &text[j..]);
    let err = load_text(&broken, "missing_fx.toml").unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("missing_fx.toml") && msg.contains("fx"), "{msg}");
    // A whole table missing.
    let start = text.find("[t_head_rgb]").unwrap();
    let end = start + text[start..].find("\n\n").unwrap_or(text.len() - start);
    let broken = format!("{}{}", &text[..start], &text[end..]);
    let msg = load_text(&broken, "missing_table.toml").unwrap_err().to_string();
    assert!(msg.contains("t_head_rgb"), "{msg}");
}

#[test]
fn an_impossible_value_is_named() {
    let text = sample_file_text();
    let i = text.find("\nfx = ").unwrap();
    let j = i + 1 + text[i + 1..].find('\n').unwrap();
    let broken = format!("{}\nfx = -5.0{}", &text[..i], &text[j..]);
    let err = load_text(&broken, "negative_fx.toml").unwrap_err();
    assert!(matches!(&err, CalibrationError::BadValue { field, .. } if field == "ir.intrinsics.fx"), "{err}");
    let text2 = {
        // Scale the first quaternion in the file to norm 2.
        let k = text.find("quaternion_xyzw = [").unwrap() + "quaternion_xyzw = [".len();
        let e = k + text[k..].find(']').unwrap();
        let vals: Vec<f64> = text[k..e]
            .split(',')
            .map(str::trim)
            .filter(|v| !v.is_empty())
            .map(|v| v.parse().unwrap())
            .collect();
        let scaled: Vec<String> = vals.iter().map(|v| format!("{}", 2.0 * v)).collect();
        format!("{}{}{}", &text[..k], scaled.join(", "), &text[e..])
    };
    let msg = load_text(&text2, "bad_quaternion.toml").unwrap_err().to_string();
    assert!(msg.contains("quaternion_xyzw") && msg.contains("norm"), "{msg}");
}
