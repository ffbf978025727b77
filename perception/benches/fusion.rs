//! Criterion benchmarks of fusion at 640x480 (nominal Kinect1, synthetic tabletop sweep): whole frames per
//! tracking mode and the bilateral filter alone. `perception::fusion::bench::run_bench` prints the fuller
//! table (stage split, map-size brackets, ATE) for `dsr bench fusion`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Point3;
use perception::fusion::filter::BilateralFilter;
use perception::fusion::synthetic::{head_sweep, SyntheticScene};
use perception::fusion::{FrameInput, Fusion, FusionParams, SensorSetup, TrackingMode};
use robots::Kinect1Rig;

fn frames(
    n: usize,
) -> Vec<(robots::sensor::DepthImage, image::RgbImage, image::GrayImage, nalgebra::Isometry3<f64>)> {
    let rig = Kinect1Rig::nominal();
    let scene = SyntheticScene::tabletop(12, 7);
    head_sweep(n, Point3::new(0.05, 0.1, 1.45), 0.35)
        .into_iter()
        .enumerate()
        .map(|(k, pose)| {
            let d = scene.render(&rig.ir, &pose);
            let c = scene.render(&rig.rgb, &(pose * rig.t_ir_rgb));
            (d.depth_image(1.42e-3, k as u64), c.rgb_image(), c.label_image(), pose)
        })
        .collect()
}

fn bench_fusion(c: &mut Criterion) {
    let rig = Kinect1Rig::nominal();
    let seq = frames(30);
    let mut group = c.benchmark_group("fusion_640x480");
    group.sample_size(20);
    for mode in [TrackingMode::Icp, TrackingMode::IcpLabel, TrackingMode::IcpRgb] {
        group.bench_function(format!("frame_{}", mode.name()), |b| {
            // A map warmed over the whole sequence, then frames fed round-trip (back and forth) so the camera
            // motion between consecutive frames stays small.
            let mut fusion =
                Fusion::new(&SensorSetup::kinect(&rig), FusionParams { mode, ..FusionParams::default() })
                    .unwrap();
            fusion.set_initial_pose(seq[0].3);
            let order: Vec<usize> = (0..seq.len()).chain((0..seq.len()).rev()).collect();
            for &k in &order[..seq.len()] {
                let f = &seq[k];
                let input = FrameInput {
                    index: k as u64,
                    time_s: 0.0,
                    depth: &f.0,
                    depth_scale_m: 0.001,
                    rgb: Some(&f.1),
                    labels: Some(&f.2),
                    t_world_prior: None,
                };
                fusion.process(&input).unwrap();
            }
            let mut i = seq.len();
            b.iter(|| {
                let k = order[i % order.len()];
                i += 1;
                let f = &seq[k];
                let input = FrameInput {
                    index: k as u64,
                    time_s: 0.0,
                    depth: &f.0,
                    depth_scale_m: 0.001,
                    rgb: Some(&f.1),
                    labels: Some(&f.2),
                    t_world_prior: None,
                };
                fusion.process(&input).unwrap()
            });
        });
    }
    let depth: Vec<f32> = seq[0].0.as_raw().iter().map(|&d| d as f32 * 1e-3).collect();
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
