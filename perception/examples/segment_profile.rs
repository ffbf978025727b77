//! Timing harness for one segmentation call of the shipped model on the 640x480 fixture frame: the median over
//! `N` runs (first argument, default 20) of pre-processing, inference, argmax and upsampling, ms. Per-node
//! timings of the interpreter: run with `ONNX_PROFILE=1` (printed to stderr per node and run).
//!
//! `SEG_DUMP_LOGITS=FILE` writes the logits (float32 little-endian) for comparisons between builds.
//!
//!     cargo run --release -p perception --example segment_profile -- 20

use std::path::Path;
use std::time::Instant;

use perception::segmentation::postprocess::{argmax_labels, upsample_labels};
use perception::segmentation::preprocess::network_input;
use perception::segmentation::{Backend, CnnSegmenter};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let runs: usize = std::env::args().nth(1).map(|s| s.parse()).transpose()?.unwrap_or(20);
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let rgb = image::open(models.join("fixtures/frame_640x480.rgb.png"))?.to_rgb8();
    let seg = CnnSegmenter::load(models.join("segnet.onnx"))?;
    let spec = seg.spec().clone();
    let mut backend = seg.backend().clone();
    let mut t = [vec![], vec![], vec![], vec![], vec![]];
    for _ in 0..runs.max(1) {
        let t0 = Instant::now();
        let (input, f) = network_input(&rgb, &spec)?;
        let t1 = Instant::now();
        let logits = backend.infer(input, &spec)?;
        let t2 = Instant::now();
        let small = argmax_labels(&logits, spec.num_classes(), spec.width, spec.height);
        let t3 = Instant::now();
        let labels = upsample_labels(&small, f);
        let t4 = Instant::now();
        if let Some(path) = std::env::var_os("SEG_DUMP_LOGITS") {
            std::fs::write(path, logits.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>())?;
        }
        std::hint::black_box(labels);
        for (k, (a, b)) in [(t0, t1), (t1, t2), (t2, t3), (t3, t4), (t0, t4)].into_iter().enumerate() {
            t[k].push((b - a).as_secs_f64() * 1e3);
        }
    }
    let names = ["preprocess", "inference", "argmax", "upsample", "total"];
    for (n, v) in names.iter().zip(t) {
        println!("{n:>12} {:8.3} ms (median of {runs})", median(v));
    }
    Ok(())
}
