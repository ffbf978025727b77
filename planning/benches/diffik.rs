//! Criterion benches: one diff-IK step (Jacobian + QP) on Drake's peer problem, one with distance rows from
//! the real iiwa model near obstacles (Jacobian + distance queries + QP), and one full IK solve. The problems
//! are `planning::bench::DiffIkProblem`, the same seeded cases `dsr bench ik` times (it prints medians over
//! 1000 cases as a table and runs Drake's script beside it).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use planning::bench::DiffIkProblem;
use planning::ik::{IkParams, IkSolver};
use planning::kinematics::iiwa14_reference_chain;

fn bench_problem(c: &mut Criterion, name: &str, mut problem: DiffIkProblem) {
    let mut i = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            i += 1;
            problem.step(black_box(i)).expect("diff-IK step")
        })
    });
}

fn diffik_step(c: &mut Criterion) {
    bench_problem(c, "diffik_step_drake_problem", DiffIkProblem::reference(256, 0).expect("problem"));
}

fn diffik_step_with_rows(c: &mut Criterion) {
    bench_problem(c, "diffik_step_with_distance_rows", DiffIkProblem::collision(256, 0).expect("problem"));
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
