//! The fusion timing table (`perception::fusion::bench`) on the synthetic 640x480 sweep, as an ignored
//! test for profiling without the root binary:
//! `cargo test --release -p perception --test fusion_bench -- --ignored --nocapture`
//! (`FUSION_BENCH_FRAMES=N` for another length). `dsr bench fusion` runs the same on the default scene.

use perception::fusion::bench::{rows, run_bench, BenchOptions, BenchSequence};

#[test]
#[ignore]
fn fusion_stage_table() {
    let frames = std::env::var("FUSION_BENCH_FRAMES").ok().and_then(|s| s.parse().ok()).unwrap_or(90);
    let (seq, scene) = BenchSequence::synthetic(frames, 1.42e-3, 7);
    let opts = BenchOptions { full_level0: true, ..BenchOptions::default() };
    let truth = |p: &nalgebra::Point3<f64>| scene.nearest_surface(p);
    let runs = run_bench(&seq, &opts, Some(&truth)).unwrap();
    for r in rows(&runs) {
        println!("{:<72} {:>10.2} {}", r.name, r.value, r.unit);
    }
}
