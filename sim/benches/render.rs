//! Renderer throughput on the Open3D peer's scenes (see `sim::render::bench_scenes`) and, once the Kinect
//! model is wired, full Kinect1 captures. `cargo bench -p sim --bench render`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sim::render::bench_scenes::{orbit_poses, peer_camera, torus_scene};
use sim::render::{render_view, RenderOptions};

fn torus(c: &mut Criterion) {
    let poses = orbit_poses(50, 1);
    let mut g = c.benchmark_group("render");
    for (name, backdrop, w, h) in [
        ("torus_backdrop_640x480_depth", true, 640, 480),
        ("torus_alone_640x480_depth", false, 640, 480),
        ("torus_alone_250x250_depth", false, 250, 250),
    ] {
        let scene = torus_scene(backdrop);
        let cam = peer_camera(w, h);
        g.throughput(Throughput::Elements((w * h) as u64));
        let mut i = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                i = (i + 1) % poses.len();
                render_view(&scene, &cam, &poses[i], &RenderOptions::depth_only())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, torus);
criterion_main!(benches);
