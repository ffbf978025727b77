//! End to end through the binary: `dsr exp2` (cap grasp) and `dsr exp3` (funnel insertion) on CI-sized runs.
//!
//! The camera parameters are the oracle's here (calibrating would dominate the test time; the runs say so in
//! every record), the labels are the CNN's. The bounds are loose enough for the CNN's label noise and tight
//! enough that a broken frame, fusion or registration stage fails them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dsr-test-exp23-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn dsr(args: &[&str], out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dsr")).args(args).arg("--out").arg(out).output().expect("dsr runs")
}

fn json_run(args: &[&str], out: &Path) -> serde_json::Value {
    let o = dsr(args, out);
    assert!(o.status.success(), "dsr {args:?} failed: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("one JSON object on stdout")
}

fn lines(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("results.jsonl"))
        .expect("results.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect()
}

fn grasp_row<'a>(s: &'a serde_json::Value, source: &str) -> &'a serde_json::Value {
    s["grasps"].as_array().unwrap().iter().find(|g| g["source"] == source).unwrap_or_else(|| panic!("{s}"))
}

#[test]
fn exp2_quick_grasps_the_cap_from_the_true_pose_and_finds_the_engine() {
    let out = temp_dir("exp2");
    let s = json_run(
        &["exp2", "--quick", "--poses", "1", "--frames", "5", "--calibration", "oracle", "--json"],
        &out,
    );
    let oracle = grasp_row(&s, "oracle");
    assert_eq!((oracle["attempts"].as_u64(), oracle["successes"].as_u64()), (Some(1), Some(1)), "{s}");
    for m in &s["spread"].as_array().unwrap()[..] {
        // Both methods find the engine to within a few millimetres at the end of the look.
        assert!(m["final_translation_mm"].as_f64().unwrap() < 8.0, "{m}");
        assert!(m["final_rotation_deg"].as_f64().unwrap() < 3.0, "{m}");
        assert_eq!(m["missing"], 0, "{m}");
    }
    let dsr_row = grasp_row(&s, "segicp-dsr");
    assert_eq!(dsr_row["attempts"], 1, "{s}");
    let records = lines(&out);
    // 5 frames x 2 methods of estimates, then SegICP, SegICP-DSR and oracle grasps.
    assert_eq!(records.len(), 5 * 2 + 3);
    for r in &records {
        assert_eq!(r["trial"], 0);
        assert_eq!(r["stages"]["calibration"], "oracle", "the oracle calibration is recorded: {r}");
        assert_eq!(r["stages"]["labels"], "cnn");
        assert!(r["version"].is_string() && r["seed"].is_u64());
    }
    let trials: Vec<_> = records.iter().filter(|r| r["record"] == "trial").collect();
    assert_eq!(trials.len(), 3);
    assert!(trials.iter().all(|t| t["stages"]["physics"] == "rapier"));
    assert_eq!(trials.iter().filter(|t| t["stages"]["pose"] == "oracle").count(), 1);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("17/20"), "paper column in the report");
    assert!(out.join("history.svg").exists() && out.join("manifest.json").exists());
}

#[test]
fn exp2_shards_merge_to_the_unsharded_run() {
    let base =
        ["exp2", "--poses", "2", "--frames", "3", "--warmup", "1", "--no-trials", "--labels", "oracle"];
    let base: Vec<&str> = base.iter().copied().chain(["--calibration", "oracle", "--json"]).collect();
    let whole = temp_dir("exp2-whole");
    json_run(&base, &whole);
    let mut dirs = Vec::new();
    for i in 0..2 {
        let d = temp_dir(&format!("exp2-shard{i}"));
        let shard = format!("{i}/2");
        let args: Vec<&str> = base.iter().copied().chain(["--shard", shard.as_str()]).collect();
        let s = json_run(&args, &d);
        assert_eq!(s["poses"], 1, "one placement per shard: {s}");
        dirs.push(d);
    }
    let merged = temp_dir("exp2-merged");
    let o = Command::new(env!("CARGO_BIN_EXE_dsr")).arg("merge").arg(&merged).args(&dirs).output().unwrap();
    assert!(o.status.success(), "merge failed: {}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("exp2 cap grasp: 2 engine placements"));
    assert!(merged.join("report.html").exists());
    // Same seed, same estimates, however the placements were split.
    let key = |r: &serde_json::Value| {
        (r["trial"].clone(), r["frame"].clone(), r["method"].clone(), r["xyz_rpy"].clone())
    };
    let (a, b) = (lines(&whole), lines(&merged));
    assert_eq!(a.len(), 2 * 3 * 2);
    assert_eq!(a.iter().map(key).collect::<Vec<_>>(), b.iter().map(key).collect::<Vec<_>>());
}

#[test]
fn exp3_quick_inserts_the_funnel_from_the_true_pose() {
    let out = temp_dir("exp3");
    let s = json_run(
        &["exp3", "--quick", "--insertions", "1", "--frames", "4", "--calibration", "oracle", "--json"],
        &out,
    );
    let rows = s["sources"].as_array().unwrap();
    let row = |k: &str| rows.iter().find(|r| r["source"] == k).unwrap_or_else(|| panic!("{s}"));
    assert_eq!(row("oracle")["successes"], 1, "the oracle insertion goes in: {s}");
    for k in ["segicp", "segicp-dsr"] {
        assert_eq!(row(k)["attempts"], 1, "{s}");
        assert!(row(k)["error_translation_mm"].as_f64().unwrap() < 8.0, "{s}");
    }
    let records = lines(&out);
    assert_eq!(records.len(), 4 * 2 + 3);
    assert!(records.iter().filter(|r| r["record"] == "trial").all(|t| t["task"] == "funnel_insertion"));
    assert!(std::fs::read_to_string(out.join("report.html")).unwrap().contains("48/50"));
}

#[test]
fn bad_arguments_fail_with_one_clear_line() {
    let out = temp_dir("bad");
    let o = dsr(&["exp2", "--poses", "0"], &out);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--poses must be at least 1"));
    let o = dsr(&["exp3", "--shard", "2/2"], &out);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("the index must be below the count"));
    let o = dsr(&["exp3", "--scene", "no_such_scene", "--quick"], &out);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no_such_scene"));
    // An output path under a regular file cannot be created.
    let file = temp_dir("bad-file");
    std::fs::write(&file, b"x").unwrap();
    let o = dsr(&["exp2", "--quick"], &file.join("sub"));
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot create the output directory"));
}
