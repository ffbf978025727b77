//! Full pose IK benchmark.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::median_p90;
use crate::ik::{IkParams, IkSolver};
use crate::kinematics::iiwa14_reference_chain;

/// Result of the IK benchmark.
#[derive(Clone, Debug, Serialize)]
pub struct IkBench {
    /// What was timed.
    pub label: String,
    /// Targets.
    pub targets: usize,
    /// Restarts allowed per target.
    pub max_restarts: usize,
    /// Fraction solved within 0.1 mm and 0.01° (this project's bar).
    pub success_rate: f64,
    /// Fraction within Drake's criterion (0.2 mm and 0.2°).
    pub success_rate_drake_criterion: f64,
    /// Median time per solve (ms), failures included.
    pub median_ms: f64,
    /// Mean time per solve (ms).
    pub mean_ms: f64,
    /// 90th percentile (ms).
    pub p90_ms: f64,
    /// Median position error of successes (mm).
    pub median_pos_err_mm: f64,
    /// Median angle error of successes (degrees).
    pub median_angle_err_deg: f64,
}

/// Drake's IK problem: targets = FK of configurations uniform in 90 % of the limits of the kinematic iiwa14
/// (flange), solved from the fixed nominal posture [0, 0.6, 0, −1.4, 0, 1, 0]; `max_restarts` = 0 is Drake's
/// single fixed initial guess, more adds seeded random restarts.
pub fn bench_ik(targets: usize, max_restarts: usize, seed: u64) -> IkBench {
    let chain = iiwa14_reference_chain();
    let q_nom = [0.0, 0.6, 0.0, -1.4, 0.0, 1.0, 0.0];
    let mut ik = IkSolver::new(chain.clone(), IkParams { max_restarts, ..Default::default() });
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let goals: Vec<_> = (0..targets)
        .map(|_| {
            let q: Vec<f64> =
                chain.joints.iter().map(|j| rng.random_range(0.9 * j.lower..=0.9 * j.upper)).collect();
            chain.fk(&q)
        })
        .collect();
    let (mut times, mut pos, mut ang) = (Vec::new(), Vec::new(), Vec::new());
    let (mut ok, mut ok_drake) = (0, 0);
    for goal in &goals {
        let t0 = Instant::now();
        let res = ik.solve(goal, &q_nom);
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        if let Ok(sol) = res {
            let reached = chain.fk(&sol.q);
            let pe = (reached.translation.vector - goal.translation.vector).norm() * 1e3;
            let ae = reached.rotation.angle_to(&goal.rotation).to_degrees();
            if pe < 0.1 && ae < 0.01 {
                ok += 1;
                pos.push(pe);
                ang.push(ae);
            }
            if pe < 0.2 && ae < 0.2 {
                ok_drake += 1;
            }
        }
    }
    let mean_ms = times.iter().sum::<f64>() / times.len().max(1) as f64;
    let (median_ms, p90_ms) = median_p90(&mut times);
    IkBench {
        label: format!("LM IK, kinematic iiwa14 flange, fixed seed, {max_restarts} restarts"),
        targets,
        max_restarts,
        success_rate: ok as f64 / targets.max(1) as f64,
        success_rate_drake_criterion: ok_drake as f64 / targets.max(1) as f64,
        median_ms,
        mean_ms,
        p90_ms,
        median_pos_err_mm: median_p90(&mut pos).0,
        median_angle_err_deg: median_p90(&mut ang).0,
    }
}
