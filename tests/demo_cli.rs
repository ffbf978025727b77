//! End to end: `dsr demo` on the default scene estimates the task objects with both methods and writes a report.
//!
//! With oracle labels and the oracle calibration (both reported as such) the engine must be found to within a
//! few millimetres in every frame; with the CNN's labels and the default calibrated cameras (the demo
//! calibrates the device from rendered target images first) within 5 mm in most frames: a regression anywhere
//! in calibration, rendering, depth registration, fusion or registration breaks this.

use std::path::PathBuf;
use std::process::Command;

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dsr-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn demo(out: &PathBuf, extra: &[&str]) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_dsr"))
        .args(["demo", "--frames", "6", "--seed", "2", "--json", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("dsr runs");
    assert!(o.status.success(), "dsr demo failed: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("one JSON object on stdout")
}

/// The demo's calibration cache for this test process (one calibration shared by the tests that need it).
fn calibration_cache() -> PathBuf {
    std::env::temp_dir().join(format!("dsr-test-calib-{}", std::process::id()))
}

fn row<'a>(summary: &'a serde_json::Value, object: &str, method: &str) -> &'a serde_json::Value {
    summary["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["object"] == object && r["method"] == method)
        .unwrap_or_else(|| panic!("no row for {object} / {method}: {summary}"))
}

#[test]
fn demo_with_cnn_labels_finds_the_engine_and_grasps_the_cap_in_physics() {
    let out = temp_dir("demo-cnn");
    let cache = calibration_cache();
    let s = demo(&out, &["--calibration-cache", cache.to_str().unwrap(), "--calibration-views", "30"]);
    assert_eq!(s["labels"], "cnn");
    assert_eq!(s["calibration"], "calibrated", "calibrated cameras are the default");
    assert_eq!(s["calibration_used"]["status"], "calibrated", "{s}");
    let rms = s["calibration_used"]["rms_px"].as_array().unwrap();
    assert!(rms.iter().all(|r| r.as_f64().unwrap() < 0.5), "calibration residuals {rms:?}");
    let single = row(&s, "engine", "SegICP");
    assert!(single["success_percent"].as_f64().unwrap() >= 80.0, "{single}");
    assert!(single["translation_mm_mean"].as_f64().unwrap() < 5.0, "{single}");
    let trials = s["trials"].as_array().unwrap();
    let sources: Vec<&str> = trials.iter().map(|t| t["pose_source"].as_str().unwrap()).collect();
    assert_eq!(
        sources,
        ["SegICP", "SegICP-DSR", "truth (oracle)"],
        "one grasp per method + the ceiling: {s}"
    );
    for t in trials {
        assert_eq!(t["planned"], true, "{t}");
        assert_eq!(t["success"], true, "{t}");
        assert!(t["lift_mm"].as_f64().unwrap() >= 30.0, "{t}");
    }
    // The funnel insertion from the same three engine poses; the true pose's is the ceiling and must go in.
    let insertions = s["insertions"].as_array().unwrap();
    assert_eq!(insertions.len(), 3, "{s}");
    let oracle = &insertions[2];
    assert_eq!(oracle["pose_source"], "truth (oracle)");
    assert_eq!(oracle["success"], true, "{oracle}");
    assert!(oracle["tip_depth_mm"].as_f64().unwrap() >= 21.0, "{oracle}");
    for t in insertions {
        assert_eq!(t["planned"], true, "{t}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for section in ["Fused labelled map", "Funnel insertion in physics", "Cap grasp in physics", "Timing"] {
        assert!(html.contains(section), "report lacks {section}");
    }
    assert!(s["dsr_loop_hz"].as_f64().unwrap() > 0.0, "{s}");
    assert!(s["surfels"].as_u64().unwrap() > 1000, "{s}");
}

#[test]
fn demo_estimates_the_engine_with_both_methods_and_writes_the_report() {
    let out = temp_dir("demo");
    let s = demo(&out, &["--labels", "oracle", "--no-trials", "--calibration", "oracle"]);
    assert_eq!(s["labels"], "oracle");
    assert_eq!(s["calibration"], "oracle");
    let single = row(&s, "engine", "SegICP");
    assert_eq!(single["success_percent"].as_f64().unwrap(), 100.0, "{single}");
    assert!(single["translation_mm_mean"].as_f64().unwrap() < 3.0, "{single}");
    let fused = row(&s, "engine", "SegICP-DSR");
    // The map needs a frame or two before the engine's surfels are confident.
    assert!(fused["success_percent"].as_f64().unwrap() >= 60.0, "{fused}");
    assert!(fused["last_translation_mm"].as_f64().unwrap() < 3.0, "{fused}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("data:image/png;base64,") && html.contains("<svg"));
    // Frames 0, 3 and 5 are shown, each with RGB, depth and the true labels, plus two map views.
    assert_eq!(html.matches("data:image/png;base64,").count(), 3 * 3 + 2, "frames and map pictures");
    assert!(s["trials"].as_array().unwrap().is_empty() && s["insertions"].as_array().unwrap().is_empty());
    let lines = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 6 * 3 * 2, "frames x objects x methods");
}

#[test]
fn demo_rejects_zero_frames_with_a_clear_error() {
    let o = Command::new(env!("CARGO_BIN_EXE_dsr"))
        .args(["demo", "--frames", "0", "--out"])
        .arg(temp_dir("demo0"))
        .output()
        .expect("dsr runs");
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--frames"));
}

#[test]
fn demo_reuses_the_cached_calibration_and_rejects_a_corrupt_or_foreign_one() {
    let dir = temp_dir("demo-cache");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("calib.toml");
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_dsr"))
            .args(["demo", "--frames", "1", "--seed", "2", "--labels", "oracle", "--no-trials", "--json"])
            .args(["--calibration-views", "12", "--calibration-file"])
            .arg(&file)
            .arg("--out")
            .arg(dir.join("out"))
            .args(extra)
            .output()
            .expect("dsr runs")
    };
    let first = run(&[]);
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    let s: serde_json::Value = serde_json::from_slice(&first.stdout).unwrap();
    assert_eq!(s["calibration_used"]["status"], "calibrated");
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("device = \"sim-kinect1-device-0\""), "{text}");
    let second = run(&[]);
    let s: serde_json::Value = serde_json::from_slice(&second.stdout).unwrap();
    assert_eq!(s["calibration_used"]["status"], "reused", "{s}");
    // Another device's file is refused, naming the file and the field.
    let foreign = run(&["--device-seed", "5"]);
    assert!(!foreign.status.success());
    let err = String::from_utf8_lossy(&foreign.stderr);
    assert!(err.contains("calib.toml") && err.contains("device") && err.contains("--recalibrate"), "{err}");
    // A corrupt file too.
    std::fs::write(&file, &text[..text.len() / 2]).unwrap();
    let corrupt = run(&[]);
    assert!(!corrupt.status.success());
    let err = String::from_utf8_lossy(&corrupt.stderr);
    assert!(err.contains("calib.toml") && err.contains("unusable"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The lines of `results.jsonl` without their timings.
fn records_without_timings(out: &std::path::Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("ms");
            v
        })
        .collect()
}

#[test]
fn demo_pipelined_and_sequential_give_the_same_records() {
    let args = ["--no-trials", "--calibration", "oracle"];
    let (pipelined, sequential) = (temp_dir("demo-pipelined"), temp_dir("demo-sequential"));
    let p = demo(&pipelined, &args);
    let s = demo(&sequential, &[&args[..], &["--sequential"]].concat());
    assert_eq!(p["schedule"], "pipelined", "pipelined is the default");
    assert_eq!(s["schedule"], "sequential");
    assert_eq!(p["labels"], "cnn");
    let (a, b) = (records_without_timings(&pipelined), records_without_timings(&sequential));
    assert_eq!(a.len(), 6 * 3 * 2, "frames x objects x methods");
    assert!(a.iter().any(|r| r["estimate"].is_object()), "some estimate: {a:?}");
    assert_eq!(a, b, "pipelined records differ from the sequential ones");
    assert_eq!(p["surfels"], s["surfels"]);
    for summary in [&p, &s] {
        let st = &summary["stage_ms"];
        assert!(st["frame_ms"].as_f64().unwrap() > 0.0, "{st}");
        assert!(summary["sweep_hz"].as_f64().unwrap() > 0.0, "{summary}");
    }
}
