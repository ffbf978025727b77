//! End to end: `dsr render` on the default scene writes a readable frame directory.

use std::path::PathBuf;
use std::process::Command;

use robots::sensor::FrameDirReader;

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dsr-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn render(out: &PathBuf, extra: &[&str]) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_dsr"))
        .args(["render", "--scene", "oil_change", "--frames", "2", "--seed", "3", "--json", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("dsr runs");
    assert!(o.status.success(), "dsr render failed: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("one JSON object on stdout")
}

#[test]
fn render_writes_two_frames_with_truth() {
    let out = temp_dir("render");
    let summary = render(&out, &[]);
    assert_eq!(summary["frames"], 2);
    assert!(summary["valid_depth_percent"].as_f64().unwrap() > 20.0);
    for i in 0..2 {
        for kind in ["rgb", "depth", "label", "label_ir", "instance"] {
            let f = out.join(format!("frame_{i:06}_{kind}.png"));
            assert!(f.is_file(), "missing {}", f.display());
        }
    }
    let reader = FrameDirReader::open(&out).expect("frame directory reads back");
    assert_eq!(reader.len(), 2);
    let (frame, truth) = reader.read(1).expect("frame 1 reads");
    assert_eq!(frame.index, 1);
    assert_eq!(frame.depth_mm.dimensions(), (640, 480));
    assert!(frame.depth_mm.pixels().any(|p| p[0] > 0));
    assert!(!truth.objects.is_empty());
    assert!(truth.objects.iter().any(|o| o.name.contains("engine")), "{:?}", truth.objects);
    assert!(frame.joints.position("head_tilt").is_some());
    // Labels: something of the task objects is in view.
    assert!(truth.labels_rgb.pixels().any(|p| p[0] == 1));
    // The two frames come from different head poses.
    assert_ne!(reader.read(0).unwrap().1.t_world_ir, truth.t_world_ir);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn render_is_reproducible_and_no_noise_differs() {
    let (a, b, c) = (temp_dir("rep-a"), temp_dir("rep-b"), temp_dir("rep-c"));
    render(&a, &[]);
    render(&b, &[]);
    render(&c, &["--no-noise"]);
    for kind in ["rgb", "depth"] {
        let name = format!("frame_000001_{kind}.png");
        let fa = std::fs::read(a.join(&name)).unwrap();
        assert_eq!(fa, std::fs::read(b.join(&name)).unwrap(), "{name} differs between identical runs");
        assert_ne!(fa, std::fs::read(c.join(&name)).unwrap(), "{name} same with and without noise");
    }
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}
