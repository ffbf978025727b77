//! The shipped segmentation model run by the pure-Rust interpreter: equality with the PyTorch outputs saved
//! by `training/segtrain/export.py` (models/fixtures), the guided-filter refinement against the labels
//! `training/segtrain/refine.py` saved for the same images (with and without flip averaging), and clear errors
//! for bad model files.

use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage};
use perception::segmentation::onnx::proto::ModelProto;
use perception::segmentation::postprocess::{
    argmax_labels, upsample_labels, upsample_logits_argmax, Upsampling,
};
use perception::segmentation::refine::Refinement;
use perception::segmentation::{CnnSegmenter, SegmentationError, Segmenter, EXPECTED_INPUT_SHAPE};
use prost::Message;

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

fn fixtures() -> serde_json::Value {
    let p = models_dir().join("fixtures/fixtures.json");
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .unwrap()
}

fn model_path() -> PathBuf {
    models_dir().join(fixtures()["model"].as_str().expect("fixtures.json names the model"))
}

fn read_f32(path: &Path) -> Vec<f32> {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    b.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("segmentation_model_test_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn pure_rust_inference_matches_pytorch_on_the_fixture_images() {
    let fx = fixtures();
    let mut seg =
        CnnSegmenter::load(model_path()).expect("the shipped model loads").with_refinement(Refinement::None);
    let spec = seg.spec().clone();
    let images = fx["images"].as_array().unwrap();
    assert!(images.len() >= 3, "want at least three fixture images");
    for img in images {
        let name = img["name"].as_str().unwrap();
        let dir = models_dir().join("fixtures");
        let rgb: RgbImage = image::open(dir.join(format!("{name}.rgb.png"))).unwrap().to_rgb8();
        let torch: GrayImage = image::open(dir.join(format!("{name}.torch_labels.png"))).unwrap().to_luma8();
        let (logits, factor) = seg.logits(&rgb).unwrap();
        assert_eq!(factor, rgb.width() / spec.width);
        let labels = argmax_labels(&logits, spec.num_classes(), spec.width, spec.height);
        let agree = labels.as_raw().iter().zip(torch.as_raw()).filter(|(a, b)| a == b).count() as f64
            / torch.as_raw().len() as f64;
        assert!(agree >= 0.999, "{name}: argmax agrees with PyTorch on {agree:.5} of pixels");
        // Logits at every 8th pixel: nearly all within 1e-3 of PyTorch. Where a pooling window holds two values
        // equal to within float rounding (flat, saturated image regions), engines that sum in a different
        // order may record the other switch and the unpooled map differs locally; onnxruntime shows the same
        // (models/fixtures/fixtures.json: argmax identical, max |diff| up to ~0.3).
        let sub = read_f32(&dir.join(format!("{name}.torch_logits_sub8.f32")));
        let (w, h) = (spec.width as usize, spec.height as usize);
        let (sw, sh) = (w.div_ceil(8), h.div_ceil(8));
        assert_eq!(sub.len(), spec.num_classes() * sw * sh);
        let mut close = 0;
        let mut max_abs = 0f32;
        let mut sum_abs = 0f64;
        for c in 0..spec.num_classes() {
            for y in 0..sh {
                for x in 0..sw {
                    let d = (logits[(c * h + y * 8) * w + x * 8] - sub[(c * sh + y) * sw + x]).abs();
                    max_abs = max_abs.max(d);
                    sum_abs += d as f64;
                    close += (d < 1e-3) as usize;
                }
            }
        }
        let frac = close as f64 / sub.len() as f64;
        let mean_abs = sum_abs / sub.len() as f64;
        assert!(frac >= 0.98, "{name}: only {frac:.4} of sampled logits within 1e-3 (max diff {max_abs})");
        assert!(mean_abs < 2e-3, "{name}: mean |logit diff| {mean_abs:.2e}");
        eprintln!(
            "{name}: argmax agreement {agree:.6}, sampled logits within 1e-3: {frac:.4}, mean |diff| {mean_abs:.1e}, max {max_abs:.2e}"
        );
        // The full-size labels (no refinement): the argmax of the bilinearly upsampled logits, which agrees
        // with the nearest upsampling of the network-size argmax away from boundaries.
        let full = seg.segment_rgb(&rgb).unwrap();
        assert_eq!(full.dimensions(), rgb.dimensions());
        assert_eq!(seg.upsampling(), Upsampling::Bilinear);
        assert_eq!(
            full,
            upsample_logits_argmax(&logits, spec.num_classes(), spec.width, spec.height, factor)
        );
        let near = upsample_labels(&labels, factor);
        let same = full.as_raw().iter().zip(near.as_raw()).filter(|(a, b)| a == b).count() as f64
            / near.as_raw().len() as f64;
        assert!(same > 0.95, "{name}: bilinear and nearest agree on only {same:.4} of pixels");
    }
}

/// Share of pixels where two label images agree.
fn agree(a: &GrayImage, b: &GrayImage) -> f64 {
    a.as_raw().iter().zip(b.as_raw()).filter(|(x, y)| x == y).count() as f64 / a.as_raw().len() as f64
}

/// A fixture image and one of its saved label images (`NAME.rgb.png`, `NAME.{suffix}.png`).
fn fixture_pair(name: &str, suffix: &str) -> (RgbImage, GrayImage) {
    let dir = models_dir().join("fixtures");
    let rgb = image::open(dir.join(format!("{name}.rgb.png"))).unwrap().to_rgb8();
    (rgb, image::open(dir.join(format!("{name}.{suffix}.png"))).unwrap().to_luma8())
}

/// Every 97th pixel's class scores sum to one (probabilities, not logits).
fn assert_probabilities(name: &str, scores: &[f32], c: usize, n: usize) {
    for i in (0..n).step_by(97) {
        let s: f32 = (0..c).map(|k| scores[k * n + i]).sum();
        assert!((s - 1.0).abs() < 1e-4, "{name}: pixel {i} sums to {s}");
    }
}

#[test]
fn the_guided_refinement_matches_the_training_package_on_the_fixture_images() {
    let fx = fixtures();
    let mut seg = CnnSegmenter::load(model_path()).expect("the shipped model loads");
    assert_eq!(seg.refinement(), Refinement::default(), "the guided filter is the default");
    let spec = seg.spec().clone();
    let (c, w, h) = (spec.num_classes(), spec.width, spec.height);
    for img in fx["images"].as_array().unwrap() {
        let name = img["name"].as_str().unwrap();
        let (rgb, want) = fixture_pair(name, "refined_labels");
        let (_, torch) = fixture_pair(name, "torch_labels");
        let (scores, factor) = seg.scores(&rgb).unwrap();
        // Probabilities: each pixel's refined scores still sum to one.
        assert_probabilities(name, &scores, c, (w * h) as usize);
        let got = argmax_labels(&scores, c, w, h);
        let (same, changed) = (agree(&got, &want), 1.0 - agree(&got, &torch));
        eprintln!(
            "{name}: refined labels agree with segtrain.refine on {same:.5}; refinement changed {changed:.4}"
        );
        assert!(same >= 0.999, "{name}: refined labels agree with the training package on only {same:.5}");
        assert!(changed > 0.0005, "{name}: the refinement changed only {changed:.5} of the labels");
        // The frame-size labels are the bilinear upsampling of the refined scores.
        assert_eq!(seg.segment_rgb(&rgb).unwrap(), upsample_logits_argmax(&scores, c, w, h, factor));
    }
}

#[test]
fn flip_averaging_matches_the_training_package_on_the_fixture_images() {
    let fx = fixtures();
    let mut plain = CnnSegmenter::load(model_path()).expect("the shipped model loads");
    let mut seg = CnnSegmenter::load(model_path()).unwrap().with_flip_average(true);
    assert!(!plain.flip_average(), "flip averaging is opt-in");
    assert!(seg.name().contains("flip-averaged"), "{}", seg.name());
    let spec = seg.spec().clone();
    let (c, w, h) = (spec.num_classes(), spec.width, spec.height);
    for img in fx["images"].as_array().unwrap() {
        let name = img["name"].as_str().unwrap();
        let (rgb, want) = fixture_pair(name, "flip_refined_labels");
        let (scores, _) = seg.scores(&rgb).unwrap();
        assert_probabilities(name, &scores, c, (w * h) as usize);
        let got = argmax_labels(&scores, c, w, h);
        let without = argmax_labels(&plain.scores(&rgb).unwrap().0, c, w, h);
        let (same, changed) = (agree(&got, &want), 1.0 - agree(&got, &without));
        eprintln!("{name}: flip-averaged labels agree with segtrain.refine on {same:.5}; flipping changed {changed:.4}");
        assert!(
            same >= 0.999,
            "{name}: flip-averaged labels agree with the training package on only {same:.5}"
        );
        assert!(changed > 0.0002, "{name}: flip averaging changed only {changed:.5} of the labels");
    }
}

#[test]
fn a_missing_model_file_names_the_file_and_the_expected_shape() {
    let p = models_dir().join("no_such_model.onnx");
    let err = CnnSegmenter::load(&p).unwrap_err();
    assert!(matches!(err, SegmentationError::ModelMissing { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("no_such_model.onnx") && msg.contains("[1, 3, 240, 320]"), "{msg}");
}

#[test]
fn corrupt_model_files_name_the_file_and_the_expected_shape() {
    let garbage = scratch("garbage.onnx");
    std::fs::write(&garbage, b"this is not a protobuf \xff\xff\xff\xff\xff").unwrap();
    let bytes = std::fs::read(model_path()).unwrap();
    let truncated = scratch("truncated.onnx");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let empty = scratch("empty.onnx");
    std::fs::write(&empty, b"").unwrap();
    for p in [garbage, truncated, empty] {
        let err = CnnSegmenter::load(&p).unwrap_err();
        assert!(matches!(err, SegmentationError::ModelCorrupt { .. }), "{}: {err:?}", p.display());
        let msg = err.to_string();
        assert!(msg.contains(&p.display().to_string()) && msg.contains("[1, 3, 240, 320]"), "{msg}");
    }
}

/// The shipped model with one change applied to its decoded protobuf, written to a scratch file.
fn edited_model(name: &str, edit: impl FnOnce(&mut ModelProto)) -> PathBuf {
    let mut m = ModelProto::decode(std::fs::read(model_path()).unwrap().as_slice()).unwrap();
    edit(&mut m);
    let p = scratch(name);
    std::fs::write(&p, m.encode_to_vec()).unwrap();
    p
}

#[test]
fn wrong_shaped_models_name_the_file_and_the_expected_shape() {
    let graph_input_640 = edited_model("input_640.onnx", |m| {
        let dims =
            &mut m.graph.as_mut().unwrap().input[0].r#type.as_mut().unwrap().tensor_type.as_mut().unwrap();
        let shape = dims.shape.as_mut().unwrap();
        shape.dim[2].dim_value = Some(480);
        shape.dim[3].dim_value = Some(640);
    });
    let four_classes = edited_model("four_classes.onnx", |m| {
        for e in &mut m.metadata_props {
            if e.key.as_deref() == Some("segicp.classes") {
                e.value = Some("background,engine,funnel,oil_bottle".into());
            }
        }
    });
    let no_metadata = edited_model("no_metadata.onnx", |m| m.metadata_props.clear());
    for p in [graph_input_640, four_classes, no_metadata] {
        let err = CnnSegmenter::load(&p).unwrap_err();
        assert!(matches!(err, SegmentationError::ModelShape { .. }), "{}: {err:?}", p.display());
        let msg = err.to_string();
        assert!(msg.contains(&p.display().to_string()), "{msg}");
        assert!(msg.contains(&format!("{:?}", EXPECTED_INPUT_SHAPE.to_vec())), "{msg}");
        assert!(msg.contains("[1, 6, 240, 320]"), "{msg}");
    }
}

#[test]
fn a_frame_that_is_not_a_multiple_of_the_model_size_is_an_error() {
    let mut seg = CnnSegmenter::load(model_path()).unwrap();
    for (w, h) in [(300, 240), (640, 240), (0, 0)] {
        let err = seg.segment_rgb(&RgbImage::new(w, h)).unwrap_err();
        assert!(matches!(err, SegmentationError::ImageSize { .. }), "{w}x{h}: {err:?}");
    }
}
