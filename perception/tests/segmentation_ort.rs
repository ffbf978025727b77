//! The two backends on the same model file (feature `ort`; ORT_DYLIB_PATH must name libonnxruntime, see
//! tools/ort/install.sh): argmax equal on at least 99.9 % of pixels.
#![cfg(feature = "ort")]

use std::path::{Path, PathBuf};

use image::RgbImage;
use perception::segmentation::postprocess::argmax_labels;
use perception::segmentation::{CnnSegmenter, OrtBackend, SegmentationError};

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

fn fixtures() -> serde_json::Value {
    let p = models_dir().join("fixtures/fixtures.json");
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .unwrap()
}

fn require_dylib() {
    assert!(
        std::env::var_os("ORT_DYLIB_PATH").is_some(),
        "the ort tests need ORT_DYLIB_PATH (export ORT_DYLIB_PATH=\"$(bash tools/ort/install.sh)\")"
    );
}

#[test]
fn ort_and_pure_rust_agree_on_the_shipped_model() {
    require_dylib();
    let fx = fixtures();
    let model = models_dir().join(fx["model"].as_str().unwrap());
    let mut pure = CnnSegmenter::load(&model).unwrap();
    let mut ort = OrtBackend::load(&model, None, 1).unwrap();
    let spec = pure.spec().clone();
    let mut images: Vec<(String, RgbImage)> = Vec::new();
    for img in fx["images"].as_array().unwrap() {
        let name = img["name"].as_str().unwrap().to_string();
        let rgb = image::open(models_dir().join(format!("fixtures/{name}.rgb.png"))).unwrap().to_rgb8();
        // The mirrored image too: a different input the fixtures did not see.
        let mirrored = image::imageops::flip_horizontal(&rgb);
        images.push((format!("{name} mirrored"), mirrored));
        images.push((name, rgb));
    }
    let (mut agree, mut total) = (0usize, 0usize);
    for (name, rgb) in &images {
        let (a, fa) = pure.logits(rgb).unwrap();
        let (b, fb) = ort.logits(rgb).unwrap();
        assert_eq!(fa, fb);
        let la = argmax_labels(&a, spec.num_classes(), spec.width, spec.height);
        let lb = argmax_labels(&b, spec.num_classes(), spec.width, spec.height);
        let same = la.as_raw().iter().zip(lb.as_raw()).filter(|(x, y)| x == y).count();
        let frac = same as f64 / la.as_raw().len() as f64;
        let max_abs = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
        eprintln!("{name}: argmax agreement {frac:.6}, max |logit diff| {max_abs:.2e}");
        assert!(frac >= 0.999, "{name}: backends agree on {frac:.5} of pixels");
        agree += same;
        total += la.as_raw().len();
        assert_eq!(ort.segment_rgb(rgb).unwrap().dimensions(), rgb.dimensions());
    }
    assert!(agree as f64 / total as f64 >= 0.999);
}

#[test]
fn ort_backend_rejects_bad_files_like_the_pure_rust_one() {
    require_dylib();
    let err = OrtBackend::load(models_dir().join("no_such_model.onnx"), None, 1).unwrap_err();
    assert!(matches!(err, SegmentationError::ModelMissing { .. }), "{err:?}");
    assert!(err.to_string().contains("[1, 3, 240, 320]"));
}
