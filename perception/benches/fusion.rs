//! Criterion benchmarks of fusion at 640x480 (nominal Kinect1, the synthetic tabletop sweep of
//! `perception::fusion::bench`): whole frames per tracking mode on a warmed map, and the bilateral filter
//! alone. `perception::fusion::bench::run_bench` (`dsr bench fusion`) gives the per-stage table.

use criterion::{criterion_group, criterion_main, Criterion};
use perception::fusion::bench::BenchSequence;
use perception::fusion::filter::BilateralFilter;
use perception::fusion::{Fusion, FusionParams, TrackingMode};

fn bench_fusion(c: &mut Criterion) {
    let (seq, _) = BenchSequence::synthetic(30, 1.42e-3, 7);
    let mut group = c.benchmark_group("fusion_640x480");
    group.sample_size(20);
    for mode in [TrackingMode::Icp, TrackingMode::IcpLabel, TrackingMode::IcpRgb] {
        group.bench_function(format!("frame_{}", mode.name()), |b| {
            // A map warmed over the whole sequence, then frames fed round-trip (back and forth) so the camera
            // motion between consecutive frames stays small.
            let mut fusion =
                Fusion::new(&seq.setup, FusionParams { mode, ..FusionParams::default() }).unwrap();
            fusion.set_initial_pose(seq.frames[0].truth.unwrap());
            let n = seq.frames.len();
            let order: Vec<usize> = (0..n).chain((0..n).rev()).collect();
            for &k in &order[..n] {
                fusion.process(&seq.input(k)).unwrap();
            }
            let mut i = n;
            b.iter(|| {
                let k = order[i % order.len()];
                i += 1;
                fusion.process(&seq.input(k)).unwrap()
            });
        });
    }
    let depth: Vec<f32> = seq.frames[0].depth.as_raw().iter().map(|&d| d as f32 * 1e-3).collect();
    let (mut s, mut o) = (vec![0.0; depth.len()], vec![0.0; depth.len()]);
    for exact in [false, true] {
        let f = BilateralFilter::new(6, 4.5, 0.03, exact);
        group
            .bench_function(if exact { "bilateral_13x13_exact" } else { "bilateral_13x13_separable" }, |b| {
                b.iter(|| f.apply(&depth, 640, 480, &mut s, &mut o))
            });
    }
    group.finish();
}

criterion_group!(benches, bench_fusion);
criterion_main!(benches);
