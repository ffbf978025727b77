//! Criterion benches: one diff-IK step (Jacobian + QP) on Drake's peer problem, one with distance rows from
//! the real iiwa model near obstacles (Jacobian + distance queries + QP), and one full IK solve.
//! `dsr bench ik` prints medians over 1000 seeded cases as a table and runs Drake's script beside it.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Isometry3, Matrix6xX, Vector6};
use parry3d_f64::shape::SharedShape;
use planning::arm::{Arm, Q_READY};
use planning::collision::CollisionWorld;
use planning::diffik::{DiffIk, DiffIkParams, DistanceRows};
use planning::ik::{IkParams, IkSolver};
use planning::kinematics::iiwa14_reference_chain;

fn diffik_step(c: &mut Criterion) {
    let chain = iiwa14_reference_chain();
    let mut params = DiffIkParams::for_chain(&chain, 0.01);
    params.q_nominal = vec![0.0, 0.6, 0.0, -1.4, 0.0, 1.0, 0.0];
    params.a_max = None;
    let mut ik = DiffIk::new(params).unwrap();
    let q = [0.3, 0.5, -0.4, -1.2, 0.6, 0.9, -0.3];
    let vd = Vector6::new(0.1, -0.05, 0.08, 0.2, -0.1, 0.15);
    let mut frames = vec![Isometry3::identity(); 7];
    let mut jac = Matrix6xX::zeros(7);
    let rows = DistanceRows::new(7);
    let mut v = vec![0.0; 7];
    c.bench_function("diffik_step_drake_problem", |b| {
        b.iter(|| {
            chain.fk_jacobian_into(black_box(&q), &mut frames, &mut jac);
            ik.solve(&q, &[0.0; 7], &jac, black_box(&vd), &rows, &mut v).unwrap()
        })
    });
}

fn diffik_step_with_rows(c: &mut Criterion) {
    let arm = Arm::iiwa(Isometry3::identity(), [0.0, -0.6], 0.085).unwrap();
    let chain = arm.chain_tcp.clone();
    let mut world = CollisionWorld::new(arm.collision.clone(), arm.t_world_base);
    let tcp = arm.world_tcp(&Q_READY).translation.vector;
    for (i, d) in
        [(0.10, 0.0, -0.02), (0.0, 0.12, 0.0), (0.0, -0.12, 0.0), (0.0, 0.0, -0.12)].into_iter().enumerate()
    {
        let p = tcp + nalgebra::Vector3::new(d.0, d.1, d.2);
        world.add_obstacle(
            &format!("box{i}"),
            &Isometry3::translation(p.x, p.y, p.z),
            SharedShape::cuboid(0.03, 0.03, 0.03),
        );
    }
    let mut params = DiffIkParams::for_chain(&chain, 0.01);
    params.q_nominal = Q_READY.to_vec();
    params.damper.d_influence = 0.06;
    let mut ik = DiffIk::new(params).unwrap();
    let vd = Vector6::new(0.05, 0.02, -0.05, 0.0, 0.1, 0.0);
    let mut frames = vec![Isometry3::identity(); 7];
    let mut jac = Matrix6xX::zeros(7);
    let mut rows = DistanceRows::new(7);
    let mut v = vec![0.0; 7];
    c.bench_function("diffik_step_with_distance_rows", |b| {
        b.iter(|| {
            chain.fk_jacobian_into(black_box(&Q_READY), &mut frames, &mut jac);
            world.distance_rows(&chain, &frames, 0.06, &mut rows);
            ik.solve(&Q_READY, &[0.0; 7], &jac, black_box(&vd), &rows, &mut v).unwrap()
        })
    });
}

fn ik_solve(c: &mut Criterion) {
    let chain = iiwa14_reference_chain();
    let mut ik = IkSolver::new(chain.clone(), IkParams::default());
    let target = chain.fk(&[1.0, -0.8, 1.5, -1.2, 2.0, 1.4, -2.0]);
    let q_nom = [0.0, 0.6, 0.0, -1.4, 0.0, 1.0, 0.0];
    c.bench_function("ik_solve_pose", |b| b.iter(|| ik.solve(black_box(&target), &q_nom)));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = diffik_step, diffik_step_with_rows, ik_solve
}
criterion_main!(benches);
