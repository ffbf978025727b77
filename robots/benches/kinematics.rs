//! Forward kinematics and Jacobian speed on the assembled system (planning calls these in tight loops).

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Matrix6xX, Point3};
use robots::models::{self, names, SystemModel};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let sys = models::system();
    let tree = &sys.tree;
    let q = SystemModel::compose_q([0.2, -0.6], &[0.1, 0.5, -0.2, -1.2, 0.3, 0.8, 0.4], 0.04);
    let tcp = tree.link_id(names::TCP).unwrap();
    let mut poses = Vec::with_capacity(tree.links().len());
    let mut jac = Matrix6xX::zeros(tree.num_positions());
    println!(
        "system: {} links, {} joints, {} positions",
        tree.links().len(),
        tree.joints().len(),
        tree.num_positions()
    );
    c.bench_function("link_poses_into (all links)", |b| {
        b.iter(|| tree.link_poses_into(black_box(&q), &mut poses))
    });
    c.bench_function("link_pose (tcp)", |b| b.iter(|| tree.link_pose(black_box(&q), tcp)));
    c.bench_function("jacobian_into (tcp)", |b| {
        b.iter(|| tree.jacobian_into(black_box(&q), tcp, &Point3::origin(), &mut jac))
    });
    c.bench_function("jacobian (tcp, allocating)", |b| {
        b.iter(|| tree.jacobian(black_box(&q), tcp, &Point3::origin()))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
