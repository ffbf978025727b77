//! Criterion benchmarks of one segmentation call (pre-processing, inference, refinement, argmax, upsampling)
//! of the shipped model on a 320x240 and a 640x480 fixture frame: the pure-Rust interpreter with and without
//! the guided-filter refinement, the refinement alone, and with the `ort` feature (and `ORT_DYLIB_PATH`) ONNX
//! Runtime on one thread.
//!
//!     cargo bench -p perception --bench segmentation
//!     ORT_DYLIB_PATH=... cargo bench -p perception --features ort --bench segmentation

use criterion::{criterion_group, criterion_main, Criterion};
use image::RgbImage;
use perception::segmentation::refine::{softmax_planes, GuidedFilter, GuidedRefine, Refinement};
use perception::segmentation::CnnSegmenter;
use std::hint::black_box;
use std::path::{Path, PathBuf};

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

fn frames() -> Vec<(&'static str, RgbImage)> {
    let fx = models_dir().join("fixtures");
    let load = |n: &str| image::open(fx.join(n)).expect("fixture frame").to_rgb8();
    vec![("320x240", load("heldout_000.rgb.png")), ("640x480", load("frame_640x480.rgb.png"))]
}

fn segmentation_benches(c: &mut Criterion) {
    let model = models_dir().join("segnet.onnx");
    let frames = frames();
    let mut pure = CnnSegmenter::load(&model).expect("the shipped model loads");
    let mut g = c.benchmark_group("segment/pure_rust");
    g.sample_size(20);
    for (size, rgb) in &frames {
        g.bench_function(*size, |b| b.iter(|| black_box(pure.segment_rgb(rgb).unwrap())));
    }
    g.finish();
    let mut plain =
        CnnSegmenter::load(&model).expect("the shipped model loads").with_refinement(Refinement::None);
    let mut g = c.benchmark_group("segment/pure_rust_no_refinement");
    g.sample_size(20);
    for (size, rgb) in &frames {
        g.bench_function(*size, |b| b.iter(|| black_box(plain.segment_rgb(rgb).unwrap())));
    }
    g.finish();
    // The refinement alone (softmax + guided filter, its buffers kept as the segmenter keeps them) on the
    // 320x240 frame's logits.
    let rgb = &frames[0].1;
    let (logits, _) = plain.logits(rgb).unwrap();
    let (w, h, n) = (rgb.width() as usize, rgb.height() as usize, (rgb.width() * rgb.height()) as usize);
    let classes = logits.len() / n;
    let guide: Vec<Vec<f32>> =
        (0..3).map(|k| rgb.as_raw().iter().skip(k).step_by(3).map(|&v| v as f32 / 255.0).collect()).collect();
    let mut filter = GuidedFilter::new(w, h, GuidedRefine::DEFAULT);
    let mut g = c.benchmark_group("refine");
    g.sample_size(30);
    g.bench_function("softmax_guided_filter_320x240", |b| {
        b.iter(|| {
            let mut p = logits.clone();
            softmax_planes(&mut p, classes, n);
            filter.apply([&guide[0], &guide[1], &guide[2]], &mut p, classes);
            black_box(p)
        })
    });
    g.finish();
    #[cfg(feature = "ort")]
    {
        if std::env::var_os("ORT_DYLIB_PATH").is_some() {
            let mut ort = perception::segmentation::OrtBackend::load(&model, None, 1).unwrap();
            let mut g = c.benchmark_group("segment/onnxruntime_1_thread");
            g.sample_size(20);
            for (size, rgb) in &frames {
                g.bench_function(*size, |b| b.iter(|| black_box(ort.segment_rgb(rgb).unwrap())));
            }
            g.finish();
        } else {
            eprintln!("ORT_DYLIB_PATH not set: skipping the onnxruntime benchmark");
        }
    }
}

criterion_group!(benches, segmentation_benches);
criterion_main!(benches);
