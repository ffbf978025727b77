//! Benchmarks shared by `dsr bench ik` and the criterion benches: the diff-IK step on Drake's peer problem,
//! the diff-IK step with collision dampers, and full pose IK. Timings are wall-clock medians on this machine.

mod diffik;
mod ik;

pub use diffik::{bench_diffik_collision, bench_diffik_reference, DiffIkBench, DiffIkProblem, StepTiming};
pub use ik::{bench_ik, IkBench};

use rand::Rng;

/// A standard normal sample (Box–Muller), so the benches need no extra distribution crate.
pub(crate) fn normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Median and 90th percentile of a sample (sorted in place).
pub(crate) fn median_p90(xs: &mut [f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    xs.sort_by(f64::total_cmp);
    (xs[xs.len() / 2], xs[(xs.len() * 9 / 10).min(xs.len() - 1)])
}
