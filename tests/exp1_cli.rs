//! End to end through the binary: `dsr exp1` on a couple of short seeded sweeps, sharded runs merged back with
//! `dsr merge`, and the errors a user can hit.
//!
//! Oracle labels and the oracle calibration (reported as such in every record) keep these fast and independent
//! of the calibration cache; the CNN path is exercised by one short run.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dsr-test-exp1-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn dsr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dsr")).args(args).output().expect("dsr runs")
}

const ORACLE: [&str; 4] = ["--labels", "oracle", "--calibration", "oracle"];

/// `dsr exp1` on 2 scenes × 8 frames (oracle stages), extra arguments appended; returns the JSON summary.
fn exp1(out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["exp1", "--scenes", "2", "--frames", "8", "--seed", "3", "--json", "--out"];
    let out_s = out.to_str().unwrap();
    args.push(out_s);
    args.extend_from_slice(&ORACLE);
    args.extend_from_slice(extra);
    let o = dsr(&args);
    assert!(o.status.success(), "dsr exp1 failed: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("one JSON object on stdout")
}

fn row<'a>(s: &'a serde_json::Value, method: &str, object: &str) -> &'a serde_json::Value {
    s["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["method"] == method && r["object"] == object)
        .unwrap_or_else(|| panic!("no row {method} / {object}: {s}"))
}

/// The records of a results file without the wall-clock fields (which differ run to run).
fn records_without_timings(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            let o = v.as_object_mut().unwrap();
            o.remove("times");
            o.remove("register_ms");
            v
        })
        .collect()
}

fn stderr_line(o: &Output) -> String {
    assert!(!o.status.success(), "expected a failure, got success: {}", String::from_utf8_lossy(&o.stdout));
    let e = String::from_utf8_lossy(&o.stderr);
    e.lines().filter(|l| l.starts_with("error:")).collect::<Vec<_>>().join("\n")
}

#[test]
fn exp1_scores_both_methods_and_shards_merge_back_to_the_unsharded_run() {
    let full = temp_dir("full");
    let s = exp1(&full, &[]);
    assert_eq!(s["config"]["perception"]["labels"], "oracle");
    assert_eq!(s["config"]["perception"]["calibration"], "oracle");
    let dsr_engine = row(&s, "SegICP-DSR", "engine");
    assert!(dsr_engine["frames"].as_u64().unwrap() >= 12, "{dsr_engine}");
    assert!(dsr_engine["success_percent"].as_f64().unwrap() >= 70.0, "{dsr_engine}");
    assert!(dsr_engine["translation_mm_mean"].as_f64().unwrap() < 5.0, "{dsr_engine}");
    let single_engine = row(&s, "SegICP", "engine");
    assert!(single_engine["success_percent"].as_f64().unwrap() >= 70.0, "{single_engine}");
    assert!(single_engine["translation_mm_mean"].as_f64().unwrap() < 5.0, "{single_engine}");
    let ceiling = row(&s, "oracle pose (ceiling)", "all");
    assert_eq!(ceiling["success_percent"].as_f64().unwrap(), 100.0, "{ceiling}");
    let overall = row(&s, "SegICP-DSR", "all");
    assert!((overall["paper"]["success_percent"].as_f64().unwrap() - 96.7).abs() < 1e-9, "{overall}");
    let html = std::fs::read_to_string(full.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("96.7"), "report has plots and the paper column");
    assert!(full.join("plots/hist_translation.svg").exists());
    let full_records = records_without_timings(&full);
    // frames × objects × methods (every builtin cluttered scene has all three objects).
    assert_eq!(full_records.len(), 2 * 8 * 3 * 3);

    // Shard 1 runs its sweep's stages one after another (the unsharded run is pipelined, the default): the
    // records must not change, and the schedule is not part of the configuration the merge checks.
    let (a, b) = (temp_dir("shard0"), temp_dir("shard1"));
    exp1(&a, &["--shard", "0/2"]);
    exp1(&b, &["--shard", "1/2", "--sequential"]);
    let merged = temp_dir("merged");
    let o = dsr(&["merge", merged.to_str().unwrap(), b.to_str().unwrap(), a.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "merge failed: {}", String::from_utf8_lossy(&o.stderr));
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(m["shards"], 2);
    assert_eq!(m["trials"], 2);
    assert_eq!(records_without_timings(&merged), full_records, "merged shards equal the unsharded run");
    assert!(std::fs::read_to_string(merged.join("report.html")).unwrap().contains("SegICP-DSR"));

    // The same shard twice, a missing shard, and a shard of another configuration are each one clear line.
    let dup = dsr(&["merge", temp_dir("m2").to_str().unwrap(), a.to_str().unwrap(), a.to_str().unwrap()]);
    assert!(stderr_line(&dup).contains("given twice"), "{}", stderr_line(&dup));
    let missing = dsr(&["merge", temp_dir("m3").to_str().unwrap(), a.to_str().unwrap()]);
    assert!(stderr_line(&missing).contains("missing shard(s) 1 of 2"), "{}", stderr_line(&missing));
    let other = temp_dir("other");
    let o = dsr(&[
        "exp1",
        "--scenes",
        "2",
        "--frames",
        "3",
        "--seed",
        "3",
        "--json",
        "--shard",
        "1/2",
        "--labels",
        "oracle",
        "--calibration",
        "oracle",
        "--out",
        other.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mismatch =
        dsr(&["merge", temp_dir("m4").to_str().unwrap(), a.to_str().unwrap(), other.to_str().unwrap()]);
    let line = stderr_line(&mismatch);
    assert!(line.contains("different configuration") && line.contains("frames: 3 vs 8"), "{line}");
    assert_eq!(line.lines().count(), 1, "{line}");
}

#[test]
fn exp1_with_cnn_labels_records_the_label_source_and_iou() {
    let out = temp_dir("cnn");
    let o = dsr(&[
        "exp1",
        "--scenes",
        "1",
        "--frames",
        "4",
        "--json",
        "--calibration",
        "oracle",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["config"]["perception"]["labels"], "cnn");
    let engine = row(&s, "SegICP", "engine");
    assert!(engine["success_percent"].as_f64().unwrap() >= 75.0, "{engine}");
    let text = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(first["labels"], "cnn");
    assert!(first["label_iou"].as_f64().unwrap() > 0.5, "{first}");
}

#[test]
fn exp1_rejects_an_unknown_scene_and_an_unwritable_output_dir_in_one_line() {
    let o =
        dsr(&["exp1", "--quick", "--scene-set", "no_such_scene", "--out", temp_dir("bad").to_str().unwrap()]);
    let line = stderr_line(&o);
    assert!(line.contains("unknown scene `no_such_scene`"), "{line}");
    assert_eq!(line.lines().count(), 1);
    // A regular file where the output directory should be.
    let file = temp_dir("file");
    std::fs::write(&file, b"not a directory").unwrap();
    let o = dsr(&["exp1", "--quick", "--out", file.join("sub").to_str().unwrap()]);
    let line = stderr_line(&o);
    assert!(line.contains("cannot create the output directory"), "{line}");
    let o = dsr(&["merge", temp_dir("m5").to_str().unwrap(), temp_dir("nonexistent").to_str().unwrap()]);
    assert!(stderr_line(&o).contains("cannot read the shard manifest"), "{}", stderr_line(&o));
}
