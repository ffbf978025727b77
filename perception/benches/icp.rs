//! Criterion benchmarks of ICP and the single-frame SegICP estimate, on the clouds of
//! `perception::registration::bench` (the cases `dsr bench icp` prints as a table with Open3D beside them).

use criterion::{criterion_group, criterion_main, Criterion};
use perception::icp::IcpMethod;
use perception::registration::bench::{register_case, IcpBenchCases};
use perception::registration::{PoseEstimate, SegIcp};
use std::hint::black_box;

fn icp_benches(c: &mut Criterion) {
    let cases = IcpBenchCases::build(1, 1, 7).unwrap();
    for (name, case) in [
        ("20k_resampled", &cases.resampled_20k[0]),
        ("20k_crop_vs_candidate", &cases.crop_vs_candidate[0]),
        ("150k_scene_to_5k_model", &cases.scene_150k[0]),
    ] {
        let mut g = c.benchmark_group(format!("icp/{name}"));
        if case.source.len() > 100_000 {
            g.sample_size(10);
        }
        for (label, method) in
            [("point_to_plane", IcpMethod::PointToPlane), ("point_to_point", IcpMethod::PointToPoint)]
        {
            // One registration including the target's kd-tree build (as Open3D builds it in every call).
            g.bench_function(label, |b| b.iter(|| black_box(register_case(case, method).unwrap())));
        }
        g.finish();
    }

    let est = SegIcp::default();
    let (crop, truth) = &cases.frames[0];
    let model = &cases.engine;
    c.bench_function("segicp/single_frame_engine_cold", |b| {
        b.iter(|| black_box(est.estimate(crop, model, None).unwrap()))
    });
    let prev = PoseEstimate::oracle("engine", model.class, *truth);
    c.bench_function("segicp/single_frame_engine_warm", |b| {
        b.iter(|| black_box(est.estimate(crop, model, Some(&prev)).unwrap()))
    });
}

criterion_group!(benches, icp_benches);
criterion_main!(benches);
