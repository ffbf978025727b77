//! Criterion benchmarks of ICP and the single-frame SegICP estimate (the same clouds as
//! `perception::registration::bench::run_icp_bench`, which `dsr bench icp` prints as a table with Open3D's
//! figures beside it).

use criterion::{criterion_group, criterion_main, Criterion};
use perception::candidates::{sample_surface, CandidateParams, PreparedMesh};
use perception::icp::{icp, IcpMethod, IcpParams, IcpTarget, RobustKernel};
use perception::registration::bench::{
    case_150k_scene, case_20k_resampled, case_crop_vs_candidate, peer_part_mesh, synthetic_engine_crop,
    IcpCase,
};
use perception::registration::{ObjectModel, PoseEstimate, SegIcp, Symmetry};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use scenes::ObjectKind;
use std::hint::black_box;

fn peer_params(method: IcpMethod) -> IcpParams {
    IcpParams {
        method,
        max_correspondence_m: 0.02,
        max_iterations: 50,
        min_fraction_change: 1e-6,
        min_rmse_change_m: 1e-6,
        min_step_m: 0.0,
        min_step_rad: 0.0,
        trim_fraction: 0.0,
        robust: RobustKernel::None,
        approximate_nearest: false,
    }
}

/// Times one registration including the target's kd-tree build (as Open3D builds it in every call).
fn bench_case(c: &mut Criterion, name: &str, case: &IcpCase, method: IcpMethod) {
    let p = peer_params(method);
    c.bench_function(name, |b| {
        b.iter(|| {
            let target =
                IcpTarget::new(case.target_points.clone(), Some(case.target_normals.clone())).unwrap();
            black_box(icp(&case.source, &target, &case.init, &p).unwrap())
        })
    });
}

fn icp_benches(c: &mut Criterion) {
    let seed = 7;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let part = PreparedMesh::new("peer part", &peer_part_mesh()).unwrap();
    let m20 = sample_surface(&part, 20_000, seed ^ 1);
    let m5 = sample_surface(&part, 5_000, seed ^ 2);
    let c20 = case_20k_resampled(&part, &m20, &mut rng, seed, 0);
    bench_case(c, "icp/20k_resampled_point_to_plane", &c20, IcpMethod::PointToPlane);
    bench_case(c, "icp/20k_resampled_point_to_point", &c20, IcpMethod::PointToPoint);
    let engine_mesh = ObjectKind::Engine.mesh();
    let engine = PreparedMesh::new("engine", &engine_mesh).unwrap();
    let model = ObjectModel::new(
        "engine",
        ObjectKind::Engine.class(),
        &engine_mesh,
        Symmetry::None,
        &CandidateParams::default(),
    )
    .unwrap();
    let cc = case_crop_vs_candidate(&model, &engine, &mut rng);
    bench_case(c, "icp/20k_crop_vs_candidate_point_to_plane", &cc, IcpMethod::PointToPlane);
    let c150 = case_150k_scene(&part, &m5, &mut rng, seed, 0);
    let mut g = c.benchmark_group("icp_150k");
    g.sample_size(10);
    let p = peer_params(IcpMethod::PointToPlane);
    g.bench_function("icp/150k_scene_to_5k_model_point_to_plane", |b| {
        b.iter(|| {
            let target =
                IcpTarget::new(c150.target_points.clone(), Some(c150.target_normals.clone())).unwrap();
            black_box(icp(&c150.source, &target, &c150.init, &p).unwrap())
        })
    });
    g.finish();

    let est = SegIcp::default();
    let (crop, truth) = synthetic_engine_crop(&mut rng, &engine);
    c.bench_function("segicp/single_frame_engine_cold", |b| {
        b.iter(|| black_box(est.estimate(&crop, &model, None).unwrap()))
    });
    let prev = PoseEstimate::oracle("engine", ObjectKind::Engine.class(), truth);
    c.bench_function("segicp/single_frame_engine_pruned", |b| {
        b.iter(|| black_box(est.estimate(&crop, &model, Some(&prev)).unwrap()))
    });
}

criterion_group!(benches, icp_benches);
criterion_main!(benches);
