//! Frame directories: write then read gives the same frames; broken directories fail naming the file/line.

use std::path::PathBuf;

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use robots::sensor::*;
use robots::Kinect1Rig;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("robots-frame-dir-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn pose(x: f64, y: f64, z: f64, r: f64, p: f64, yw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(r, p, yw))
}

fn sample(index: u64, rig: &Kinect1Rig) -> (Frame, FrameTruth) {
    let (w, h) = (rig.rgb.width(), rig.rgb.height());
    let rgb = image::RgbImage::from_fn(w, h, |u, v| {
        image::Rgb([(u % 256) as u8, (v % 256) as u8, (index * 7) as u8])
    });
    let depth_mm = DepthImage::from_fn(rig.ir.width(), rig.ir.height(), |u, v| {
        image::Luma([if (u + v) % 13 == 0 { 0 } else { (500 + u * 5 + v + index as u32) as u16 }])
    });
    let labels_rgb = image::GrayImage::from_fn(w, h, |u, _| image::Luma([(u / 100) as u8]));
    let labels_ir =
        image::GrayImage::from_fn(rig.ir.width(), rig.ir.height(), |_, v| image::Luma([(v / 100) as u8]));
    let instances_rgb = InstanceImage::from_fn(w, h, |u, v| image::Luma([(u * 3 + v * 1000) as u16]));
    let frame = Frame {
        index,
        time_s: index as f64 / 30.0,
        rgb,
        depth_mm,
        joints: JointState { names: vec!["head_pan".into(), "head_tilt".into()], positions: vec![0.1, -0.6] },
    };
    let truth = FrameTruth {
        labels_rgb,
        labels_ir,
        instances_rgb,
        rig: *rig,
        t_world_ir: pose(0.01, 0.1, 1.47, -2.1, 0.02, -1.5),
        t_world_rgb: pose(0.01, 0.075, 1.47, -2.1, 0.03, -1.5),
        objects: vec![
            ObjectTruth {
                name: "engine".into(),
                class_id: 1,
                instance_id: 1,
                t_world_object: pose(0.7, 0.0, 0.72, 0.0, 0.0, 0.3),
            },
            ObjectTruth {
                name: "cap".into(),
                class_id: 4,
                instance_id: 2,
                t_world_object: pose(0.72, 0.05, 0.95, 0.1, 0.0, 0.0),
            },
        ],
    };
    (frame, truth)
}

fn assert_pose_eq(a: &Isometry3<f64>, b: &Isometry3<f64>) {
    assert!((a.translation.vector - b.translation.vector).norm() < 1e-15);
    assert!(a.rotation.angle_to(&b.rotation) < 1e-12);
}

#[test]
fn write_then_read_round_trips() {
    let dir = temp_dir("round-trip");
    let rig = Kinect1Rig::nominal().perturbed(5);
    let frames: Vec<_> = (0..3).map(|i| sample(i, &rig)).collect();
    let mut w = FrameDirWriter::create(&dir).unwrap();
    for (f, t) in &frames {
        w.write(f, t).unwrap();
    }
    assert_eq!(w.len(), 3);
    drop(w);
    assert!(dir.join("frame_000002_depth.png").exists() && dir.join("frame_000000_label_ir.png").exists());
    let r = FrameDirReader::open(&dir).unwrap();
    assert_eq!(r.len(), 3);
    for (i, (f, t)) in frames.iter().enumerate() {
        let (f2, t2) = r.read(i).unwrap();
        assert_eq!(&f2, f);
        assert_eq!(f2.depth_mm, f.depth_mm);
        assert_eq!(t2.labels_rgb, t.labels_rgb);
        assert_eq!(t2.labels_ir, t.labels_ir);
        assert_eq!(t2.instances_rgb, t.instances_rgb);
        assert_eq!(t2.rig.ir, t.rig.ir);
        assert_eq!(t2.rig.rgb, t.rig.rgb);
        assert_pose_eq(&t2.rig.t_ir_rgb, &t.rig.t_ir_rgb);
        assert_pose_eq(&t2.rig.t_ir_projector, &t.rig.t_ir_projector);
        assert_pose_eq(&t2.t_world_ir, &t.t_world_ir);
        assert_pose_eq(&t2.t_world_rgb, &t.t_world_rgb);
        assert_eq!(t2.objects.len(), t.objects.len());
        for (a, b) in t2.objects.iter().zip(&t.objects) {
            assert_eq!((&a.name, a.class_id, a.instance_id), (&b.name, b.class_id, b.instance_id));
            assert_pose_eq(&a.t_world_object, &b.t_world_object);
        }
        assert_eq!(r.read_frame(i).unwrap(), *f);
    }
    // The JSON holds the documented pose format.
    let text = std::fs::read_to_string(dir.join(FRAMES_JSONL)).unwrap();
    let v: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(v["t_world_ir"]["translation"].as_array().unwrap().len(), 3);
    assert_eq!(v["t_world_ir"]["quaternion_xyzw"].as_array().unwrap().len(), 4);
    assert_eq!(v["objects"][1]["name"], "cap");
    assert!(matches!(r.read(3), Err(FrameDirError::OutOfRange { .. })));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn broken_directories_name_the_file_and_line() {
    let dir = temp_dir("broken");
    let rig = Kinect1Rig::nominal();
    let mut w = FrameDirWriter::create(&dir).unwrap();
    for i in 0..2 {
        let (f, t) = sample(i, &rig);
        w.write(&f, &t).unwrap();
    }
    drop(w);
    let jsonl = dir.join(FRAMES_JSONL);
    let good = std::fs::read_to_string(&jsonl).unwrap();

    // Bad JSON on line 2.
    std::fs::write(&jsonl, format!("{}\n{{\"index\": 1,\n", good.lines().next().unwrap())).unwrap();
    let e = FrameDirReader::open(&dir).unwrap_err().to_string();
    assert!(e.contains("frames.jsonl") && e.contains("line 2"), "{e}");

    // A non-unit quaternion is named by field.
    let mut v: serde_json::Value = serde_json::from_str(good.lines().next().unwrap()).unwrap();
    v["objects"][0]["t_world_object"]["quaternion_xyzw"] = serde_json::json!([0.0, 0.0, 0.0, 2.0]);
    std::fs::write(&jsonl, format!("{v}\n")).unwrap();
    let e = FrameDirReader::open(&dir).unwrap_err().to_string();
    assert!(e.contains("line 1") && e.contains("objects[engine].t_world_object"), "{e}");

    // Missing PNG.
    std::fs::write(&jsonl, &good).unwrap();
    std::fs::remove_file(dir.join("frame_000001_rgb.png")).unwrap();
    let r = FrameDirReader::open(&dir).unwrap();
    let e = r.read(1).unwrap_err().to_string();
    assert!(e.contains("frame_000001_rgb.png"), "{e}");

    // Wrong bit depth: an 8-bit depth image.
    image::GrayImage::new(640, 480).save(dir.join("frame_000000_depth.png")).unwrap();
    let e = r.read(0).unwrap_err().to_string();
    assert!(e.contains("frame_000000_depth.png") && e.contains("16-bit"), "{e}");

    // Wrong size.
    let (f, _) = sample(0, &rig);
    f.depth_mm.save(dir.join("frame_000000_depth.png")).unwrap();
    image::GrayImage::new(320, 240).save(dir.join("frame_000000_label.png")).unwrap();
    let e = r.read(0).unwrap_err().to_string();
    assert!(e.contains("frame_000000_label.png") && e.contains("640x480") && e.contains("320x240"), "{e}");

    // Missing frames.jsonl.
    std::fs::remove_file(&jsonl).unwrap();
    let e = FrameDirReader::open(&dir).unwrap_err().to_string();
    assert!(e.contains("frames.jsonl"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_writer_rejects_images_that_do_not_fit_the_cameras() {
    let dir = temp_dir("inconsistent");
    let rig = Kinect1Rig::nominal();
    let (mut f, t) = sample(0, &rig);
    f.depth_mm = DepthImage::new(320, 240);
    let mut w = FrameDirWriter::create(&dir).unwrap();
    let e = w.write(&f, &t).unwrap_err().to_string();
    assert!(e.contains("depth"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn pose_record_round_trip_and_rejection() {
    let t = pose(0.3, -0.2, 1.0, 0.4, -0.3, 2.0);
    let rec = PoseRecord::from(&t);
    let back: PoseRecord = serde_json::from_str(&serde_json::to_string(&rec).unwrap()).unwrap();
    assert_eq!(back, rec);
    assert_pose_eq(&back.to_isometry().unwrap(), &t);
    assert!(PoseRecord { translation: [0.0; 3], quaternion_xyzw: [0.0, 0.0, 0.0, 2.0] }
        .to_isometry()
        .is_none());
}
