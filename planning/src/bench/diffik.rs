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
use crate::diffik::{DiffIk, DiffIkOutcome, DiffIkParams, DiffIkStatus, DistanceRows};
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

/// One benchmark problem: a chain, its diff-IK solver, optional obstacles and seeded cases, so that `dsr bench
/// ik` and the criterion benches time exactly the same steps.
pub struct DiffIkProblem {
    /// What is timed.
    pub label: String,
    chain: SerialChain,
    ik: DiffIk,
    world: Option<CollisionWorld>,
    d_influence: f64,
    cases: Vec<(Vec<f64>, Vector6<f64>)>,
    frames: Vec<Isometry3<f64>>,
    jac: Matrix6xX<f64>,
    rows: DistanceRows,
    v: Vec<f64>,
    zero: Vec<f64>,
}

/// Wall time of one step's parts (µs).
#[derive(Clone, Copy, Debug)]
pub struct StepTiming {
    /// Jacobian + distance queries + QP.
    pub total_us: f64,
    /// Distance queries alone.
    pub query_us: f64,
}

impl DiffIkProblem {
    /// Drake's peer problem (`../shared/peers/bench_diffik.py`): the kinematic iiwa14, configurations uniform in
    /// 80 % of the limits, spatial velocities with |ω| ≤ ~0.5 rad/s and |v| ≤ ~0.25 m/s, dt = 10 ms, joint
    /// position and velocity limits, nominal posture [0, 0.6, 0, −1.4, 0, 1, 0], no collision rows.
    ///
    /// # Errors
    /// Propagates solver setup errors.
    pub fn reference(cases: usize, seed: u64) -> Result<Self, PlanningError> {
        let chain = iiwa14_reference_chain();
        let mut params = DiffIkParams::for_chain(&chain, 0.01);
        params.q_nominal = vec![0.0, 0.6, 0.0, -1.4, 0.0, 1.0, 0.0];
        params.a_max = None;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cases = (0..cases)
            .map(|_| {
                let q =
                    chain.joints.iter().map(|j| rng.random_range(0.8 * j.lower..=0.8 * j.upper)).collect();
                let sw = rng.random_range(0.0..1.0);
                let sv = rng.random_range(0.0..1.0);
                let w = [0; 3].map(|_| normal(&mut rng) * 0.5 / 3f64.sqrt() * sw);
                let v = [0; 3].map(|_| normal(&mut rng) * 0.25 / 3f64.sqrt() * sv);
                (q, Vector6::new(v[0], v[1], v[2], w[0], w[1], w[2]))
            })
            .collect();
        Self::new(chain, params, cases, None, "diff-IK, Drake's problem (limits, no collision)")
    }

    /// The real iiwa14 + 2F-85 near the ready posture over a table, four 6 cm boxes 3–6 cm from the gripper
    /// (front, both sides, below), damper influence distance 0.06 m, so that about ten pairs enter the QP;
    /// random commands of ~0.1 m/s and ~0.1 rad/s per axis (many push into a box, so α < 1 is common).
    ///
    /// # Errors
    /// Propagates model and solver errors.
    pub fn collision(cases: usize, seed: u64) -> Result<Self, PlanningError> {
        let arm = Arm::iiwa(Isometry3::identity(), [0.0, -0.6], 0.085)?;
        let chain = arm.chain_tcp.clone();
        let mut world = CollisionWorld::new(arm.collision.clone(), arm.t_world_base);
        let tcp = arm.world_tcp(&Q_READY).translation.vector;
        world.add_obstacle(
            "table",
            &Isometry3::translation(0.75, 0.0, 0.70),
            SharedShape::cuboid(0.40, 0.60, 0.02),
        );
        for (i, (dx, dy, dz)) in [(0.10, 0.0, -0.02), (0.0, 0.12, 0.0), (0.0, -0.12, 0.0), (0.0, 0.0, -0.12)]
            .into_iter()
            .enumerate()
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
        let cases = (0..cases)
            .map(|_| {
                let q = Q_READY.iter().map(|&x| x + rng.random_range(-0.05..0.05)).collect();
                let v = [0; 6].map(|_| normal(&mut rng) * 0.1);
                (q, Vector6::from_column_slice(&v))
            })
            .collect();
        Self::new(
            chain,
            params,
            cases,
            Some(world),
            "diff-IK, iiwa+2F-85, ~10 distance rows (4 boxes, table, self pairs)",
        )
    }

    fn new(
        chain: SerialChain,
        params: DiffIkParams,
        cases: Vec<(Vec<f64>, Vector6<f64>)>,
        world: Option<CollisionWorld>,
        label: &str,
    ) -> Result<Self, PlanningError> {
        let d_influence = params.damper.d_influence;
        let ik = DiffIk::new(params)?;
        let n = chain.dof();
        Ok(DiffIkProblem {
            label: label.into(),
            chain,
            ik,
            world,
            d_influence,
            cases,
            frames: vec![Isometry3::identity(); n],
            jac: Matrix6xX::zeros(n),
            rows: DistanceRows::new(n),
            v: vec![0.0; n],
            zero: vec![0.0; n],
        })
    }

    /// Number of seeded cases.
    pub fn len(&self) -> usize {
        self.cases.len()
    }

    /// Whether there are no cases.
    pub fn is_empty(&self) -> bool {
        self.cases.is_empty()
    }

    /// One diff-IK step on case `i % len`: FK + Jacobian, distance rows (with obstacles), the QP.
    ///
    /// # Errors
    /// Propagates solver errors.
    pub fn step(&mut self, i: usize) -> Result<(DiffIkOutcome, StepTiming), PlanningError> {
        let (q, vd) = &self.cases[i % self.cases.len()];
        let t0 = Instant::now();
        self.chain.fk_jacobian_into(q, &mut self.frames, &mut self.jac);
        let t1 = Instant::now();
        if let Some(w) = self.world.as_mut() {
            w.distance_rows(&self.chain, &self.frames, self.d_influence, &mut self.rows);
        }
        let t2 = Instant::now();
        let out = self.ik.solve(q, &self.zero, &self.jac, vd, &self.rows, &mut self.v)?;
        let t3 = Instant::now();
        let timing =
            StepTiming { total_us: (t3 - t0).as_secs_f64() * 1e6, query_us: (t2 - t1).as_secs_f64() * 1e6 };
        Ok((out, timing))
    }
}

/// Drake's peer problem ([`DiffIkProblem::reference`]), `calls` timed steps after 20 warm-up steps.
///
/// # Errors
/// Propagates solver setup errors.
pub fn bench_diffik_reference(calls: usize, seed: u64) -> Result<DiffIkBench, PlanningError> {
    run(DiffIkProblem::reference(calls + WARM_UP, seed)?)
}

/// The collision problem ([`DiffIkProblem::collision`]), `calls` timed steps after 20 warm-up steps.
///
/// # Errors
/// Propagates model and solver errors.
pub fn bench_diffik_collision(calls: usize, seed: u64) -> Result<DiffIkBench, PlanningError> {
    run(DiffIkProblem::collision(calls + WARM_UP, seed)?)
}

/// Untimed first steps (the first QP set-ups per row count).
const WARM_UP: usize = 20;

fn run(mut problem: DiffIkProblem) -> Result<DiffIkBench, PlanningError> {
    let (mut t_all, mut t_query) = (Vec::new(), Vec::new());
    let (mut rows_sum, mut iters, mut solved, mut stuck, mut none) = (0usize, 0usize, 0, 0, 0);
    for i in 0..problem.len() {
        let (out, timing) = problem.step(i)?;
        if i < WARM_UP {
            continue;
        }
        t_all.push(timing.total_us);
        t_query.push(timing.query_us);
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
        label: problem.label,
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
