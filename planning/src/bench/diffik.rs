//! Diff-IK step benchmarks.

use std::time::Instant;

use nalgebra::{Isometry3, Matrix6xX, Vector6};
use parry3d_f64::shape::SharedShape;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::{median_p90, normal};
use crate::arm::{Arm, Q_READY};
use crate::collision::CollisionWorld;
use crate::diffik::{DiffIk, DiffIkParams, DiffIkStatus, DistanceRows};
use crate::error::PlanningError;
use crate::kinematics::{iiwa14_reference_chain, SerialChain};

/// Result of a diff-IK benchmark.
#[derive(Clone, Debug, Serialize)]
pub struct DiffIkBench {
    /// What was timed.
    pub label: String,
    /// Timed calls.
    pub calls: usize,
    /// Median time per step (µs): Jacobian + distance queries + QP.
    pub median_us: f64,
    /// 90th percentile (µs).
    pub p90_us: f64,
    /// Median time of the distance queries alone (µs; 0 without collision).
    pub median_query_us: f64,
    /// Mean number of distance rows in the QP.
    pub mean_rows: f64,
    /// Mean interior-point iterations.
    pub mean_iterations: f64,
    /// Steps that returned `Solved`.
    pub solved: usize,
    /// Steps that returned `Stuck` (α < 1e-3).
    pub stuck: usize,
    /// Steps with no solution.
    pub no_solution: usize,
}

/// Drake's peer problem (`../shared/peers/bench_diffik.py`): the kinematic iiwa14, configurations uniform in
/// 80 % of the limits, spatial velocities with |ω| ≤ ~0.5 rad/s and |v| ≤ ~0.25 m/s, dt = 10 ms, joint position
/// and velocity limits, nominal posture [0, 0.6, 0, −1.4, 0, 1, 0], no collision rows.
///
/// # Errors
/// Propagates solver setup errors.
pub fn bench_diffik_reference(calls: usize, seed: u64) -> Result<DiffIkBench, PlanningError> {
    let chain = iiwa14_reference_chain();
    let mut params = DiffIkParams::for_chain(&chain, 0.01);
    params.q_nominal = vec![0.0, 0.6, 0.0, -1.4, 0.0, 1.0, 0.0];
    params.a_max = None;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cases: Vec<(Vec<f64>, Vector6<f64>)> = (0..calls + 20)
        .map(|_| {
            let q = chain.joints.iter().map(|j| rng.random_range(0.8 * j.lower..=0.8 * j.upper)).collect();
            let sw = rng.random_range(0.0..1.0);
            let sv = rng.random_range(0.0..1.0);
            let w = [0; 3].map(|_| normal(&mut rng) * 0.5 / 3f64.sqrt() * sw);
            let v = [0; 3].map(|_| normal(&mut rng) * 0.25 / 3f64.sqrt() * sv);
            (q, Vector6::new(v[0], v[1], v[2], w[0], w[1], w[2]))
        })
        .collect();
    run(&chain, params, &cases, None, "diff-IK, Drake's problem (limits, no collision)")
}

/// The real iiwa14 + 2F-85 near the ready posture over a table, four 6 cm boxes 3–6 cm from the gripper
/// (front, both sides, below), damper influence distance 0.06 m, so that about ten pairs enter the QP;
/// random commands of ~0.1 m/s and ~0.1 rad/s per axis (many push into a box, so α < 1 is common).
///
/// # Errors
/// Propagates model and solver errors.
pub fn bench_diffik_collision(calls: usize, seed: u64) -> Result<DiffIkBench, PlanningError> {
    let arm = Arm::iiwa(Isometry3::identity(), [0.0, -0.6], 0.085)?;
    let chain = arm.chain_tcp.clone();
    let mut world = CollisionWorld::new(arm.collision.clone(), arm.t_world_base);
    let tcp = arm.world_tcp(&Q_READY).translation.vector;
    world.add_obstacle(
        "table",
        &Isometry3::translation(0.75, 0.0, 0.70),
        SharedShape::cuboid(0.40, 0.60, 0.02),
    );
    for (i, (dx, dy, dz)) in
        [(0.10, 0.0, -0.02), (0.0, 0.12, 0.0), (0.0, -0.12, 0.0), (0.0, 0.0, -0.12)].into_iter().enumerate()
    {
        let p = tcp + nalgebra::Vector3::new(dx, dy, dz);
        world.add_obstacle(
            &format!("box{i}"),
            &Isometry3::translation(p.x, p.y, p.z),
            SharedShape::cuboid(0.03, 0.03, 0.03),
        );
    }
    let mut params = DiffIkParams::for_chain(&chain, 0.01);
    params.q_nominal = Q_READY.to_vec();
    params.damper.d_influence = 0.06;
    params.a_max = None;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cases: Vec<(Vec<f64>, Vector6<f64>)> = (0..calls + 20)
        .map(|_| {
            let q = Q_READY.iter().map(|&x| x + rng.random_range(-0.05..0.05)).collect();
            let v = [0; 6].map(|_| normal(&mut rng) * 0.1);
            (q, Vector6::from_column_slice(&v))
        })
        .collect();
    run(
        &chain,
        params,
        &cases,
        Some(&mut world),
        "diff-IK, iiwa+2F-85, ~10 distance rows (4 boxes, table, self pairs)",
    )
}

fn run(
    chain: &SerialChain,
    params: DiffIkParams,
    cases: &[(Vec<f64>, Vector6<f64>)],
    mut world: Option<&mut CollisionWorld>,
    label: &str,
) -> Result<DiffIkBench, PlanningError> {
    let d_infl = params.damper.d_influence;
    let mut ik = DiffIk::new(params)?;
    let n = chain.dof();
    let mut frames = vec![Isometry3::identity(); n];
    let mut jac = Matrix6xX::zeros(n);
    let mut rows = DistanceRows::new(n);
    let mut v = vec![0.0; n];
    let zero = vec![0.0; n];
    let (mut t_all, mut t_query) = (Vec::new(), Vec::new());
    let (mut rows_sum, mut iters, mut solved, mut stuck, mut none) = (0usize, 0usize, 0, 0, 0);
    for (i, (q, vd)) in cases.iter().enumerate() {
        let t0 = Instant::now();
        chain.fk_jacobian_into(q, &mut frames, &mut jac);
        let t1 = Instant::now();
        if let Some(w) = world.as_deref_mut() {
            w.distance_rows(chain, &frames, d_infl, &mut rows);
        }
        let t2 = Instant::now();
        let out = ik.solve(q, &zero, &jac, vd, &rows, &mut v)?;
        let t3 = Instant::now();
        if i < 20 {
            continue; // warm-up (first QP setups per row count)
        }
        t_all.push((t3 - t0).as_secs_f64() * 1e6);
        t_query.push((t2 - t1).as_secs_f64() * 1e6);
        rows_sum += out.collision_rows_used;
        iters += out.iterations as usize;
        match out.status {
            DiffIkStatus::Solved => solved += 1,
            DiffIkStatus::Stuck => stuck += 1,
            DiffIkStatus::NoSolution => none += 1,
        }
    }
    let calls = t_all.len();
    let (median_us, p90_us) = median_p90(&mut t_all);
    let (median_query_us, _) = median_p90(&mut t_query);
    Ok(DiffIkBench {
        label: label.into(),
        calls,
        median_us,
        p90_us,
        median_query_us,
        mean_rows: rows_sum as f64 / calls.max(1) as f64,
        mean_iterations: iters as f64 / calls.max(1) as f64,
        solved,
        stuck,
        no_solution: none,
    })
}
