//! Physics throughput: one simulated second (1000 steps at 1 kHz) of the oil-change scene with the arm
//! swaying, rapier3d-f64. (`dsr bench physics` prints the real-time factor, and MuJoCo beside it when built
//! with the `mujoco` feature.)

use criterion::{criterion_group, criterion_main, Criterion};
use sim::physics::setup::world_from_scene;
use sim::physics::{bench, PhysicsParams, PhysicsWorld};

fn physics(c: &mut Criterion) {
    let system = robots::models::system();
    let scene = scenes::Scene::resolve("oil_change").expect("builtin scene");
    let instance = scene.instantiate(1).expect("scene instance");
    let spec =
        world_from_scene(&system, &instance, &[0.0, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0]).expect("world spec");
    let mut world = PhysicsWorld::new(&spec, PhysicsParams::default()).expect("world");
    world.run_for(bench::SETTLE_S);
    let plan = bench::sway_plan(&world, 1000.0);
    world.set_plan(plan).expect("plan");
    let snap = world.snapshot();
    let mut group = c.benchmark_group("physics");
    group.sample_size(10);
    group.bench_function("rapier_oil_change_1000_steps", |b| {
        b.iter(|| {
            world.restore(&snap);
            for _ in 0..1000 {
                world.step();
            }
        })
    });
    group.finish();
}

criterion_group!(benches, physics);
criterion_main!(benches);
