//! Time parametrisation: a joint path (spline through waypoints) is traversed with a quintic (minimum-jerk)
//! time scaling `u(t)`, rest to rest, with the shortest duration that keeps every joint within its velocity,
//! acceleration and jerk limits.
//!
//! Because `q̇ = q'u̇`, `q̈ = q''u̇² + q'ü`, `q⃛ = q'''u̇³ + 3q''u̇ü + q'u⃛`, stretching the duration by `c`
//! divides velocities by `c`, accelerations by `c²` and jerks by `c³` exactly, so the duration follows from
//! the peaks at T = 1 without iteration.

use super::spline::JointSpline;
use super::types::{JointTrajectory, TrajectoryPoint};
use crate::kinematics::SerialChain;

/// Per-joint motion limits used for time parametrisation and validation.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionLimits {
    /// Velocity limits (rad/s).
    pub velocity: Vec<f64>,
    /// Acceleration limits (rad/s²).
    pub acceleration: Vec<f64>,
    /// Jerk limits (rad/s³).
    pub jerk: Vec<f64>,
}

/// Acceleration limit the validator assumes when none is given (rad/s²). URDFs carry none; KUKA does not
/// publish the iiwa's, this is a conservative figure for slow, precise task motions.
pub const DEFAULT_ACCELERATION_LIMIT: f64 = 5.0;
/// Jerk limit the validator assumes when none is given (rad/s³).
pub const DEFAULT_JERK_LIMIT: f64 = 50.0;

impl MotionLimits {
    /// The chain's URDF velocity limits scaled by `velocity_scale`, uniform acceleration and jerk limits.
    pub fn for_chain(chain: &SerialChain, velocity_scale: f64, acceleration: f64, jerk: f64) -> MotionLimits {
        let n = chain.dof();
        MotionLimits {
            velocity: chain.velocity_limits().iter().map(|v| v * velocity_scale).collect(),
            acceleration: vec![acceleration; n],
            jerk: vec![jerk; n],
        }
    }

    /// What the task planners use: half the URDF speed, 2 rad/s², 15 rad/s³ (well inside the validator's
    /// defaults, so finite-difference estimates never brush the limits).
    pub fn planning(chain: &SerialChain) -> MotionLimits {
        MotionLimits::for_chain(chain, 0.5, 2.0, 15.0)
    }

    /// What the validator checks by default: the URDF speed, [`DEFAULT_ACCELERATION_LIMIT`],
    /// [`DEFAULT_JERK_LIMIT`].
    pub fn validation(chain: &SerialChain) -> MotionLimits {
        MotionLimits::for_chain(chain, 1.0, DEFAULT_ACCELERATION_LIMIT, DEFAULT_JERK_LIMIT)
    }
}

fn quintic(tau: f64) -> [f64; 4] {
    let t = tau.clamp(0.0, 1.0);
    let (t2, t3) = (t * t, t * t * t);
    [
        10.0 * t3 - 15.0 * t2 * t2 + 6.0 * t3 * t2,
        30.0 * t2 - 60.0 * t3 + 30.0 * t2 * t2,
        60.0 * t - 180.0 * t2 + 120.0 * t3,
        60.0 - 360.0 * t + 360.0 * t2,
    ]
}

/// The shortest rest-to-rest duration (s) for `spline` under `limits` (at least `min_duration`).
pub fn min_duration(spline: &JointSpline, limits: &MotionLimits, min_duration: f64) -> f64 {
    let n = spline.dof();
    let (mut q, mut d1, mut d2, mut d3) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut rv, mut ra, mut rj) = (0.0f64, 0.0f64, 0.0f64);
    let samples = 600;
    for k in 0..=samples {
        let tau = k as f64 / samples as f64;
        let [u, ud, udd, uddd] = quintic(tau);
        spline.eval(u, &mut q, &mut d1, &mut d2, &mut d3);
        for j in 0..n {
            let v = d1[j] * ud;
            let a = d2[j] * ud * ud + d1[j] * udd;
            let jk = d3[j] * ud * ud * ud + 3.0 * d2[j] * ud * udd + d1[j] * uddd;
            rv = rv.max(v.abs() / limits.velocity[j]);
            ra = ra.max(a.abs() / limits.acceleration[j]);
            rj = rj.max(jk.abs() / limits.jerk[j]);
        }
    }
    // 2 % margin for peaks between the samples.
    (1.02 * rv.max(ra.sqrt()).max(rj.cbrt())).max(min_duration)
}

/// Samples `spline` every `dt` seconds over the shortest whole number of periods allowed by `limits`, with
/// analytic velocities.
pub fn time_parametrise(
    spline: &JointSpline,
    limits: &MotionLimits,
    dt: f64,
    joint_names: &[String],
) -> JointTrajectory {
    let n = spline.dof();
    // A whole number of periods: a short last interval would make finite-difference checks blow up.
    let duration = (min_duration(spline, limits, dt) / dt - 1e-9).ceil().max(1.0) * dt;
    let (mut q, mut d1, mut d2, mut d3) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut traj = JointTrajectory::new(joint_names.to_vec());
    let steps = (duration / dt).ceil() as usize;
    for k in 0..=steps {
        let t = (k as f64 * dt).min(duration);
        if k > 0 && t <= traj.duration() {
            break;
        }
        let [u, ud, _, _] = quintic(t / duration);
        spline.eval(u, &mut q, &mut d1, &mut d2, &mut d3);
        let vel = d1.iter().map(|x| x * ud / duration).collect();
        traj.points.push(TrajectoryPoint { time_s: t, positions: q.clone(), velocities: Some(vel) });
    }
    traj
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duration_respects_each_limit_kind() {
        let names: Vec<String> = vec!["a".into(), "b".into()];
        let spline = JointSpline::new(vec![vec![0.0, 0.0], vec![1.0, -0.5]]);
        let lim = MotionLimits { velocity: vec![1.0, 1.0], acceleration: vec![100.0; 2], jerk: vec![1e4; 2] };
        // Velocity-bound: peak of the quintic is 1.875/T per unit distance.
        let t = min_duration(&spline, &lim, 0.0);
        assert!((t - 1.02 * 1.875).abs() < 1e-3, "{t}");
        let traj = time_parametrise(&spline, &lim, 0.01, &names);
        let last = traj.points.last().unwrap();
        assert!((last.positions[0] - 1.0).abs() < 1e-12 && (last.positions[1] + 0.5).abs() < 1e-12);
        assert!(last.velocities.as_ref().unwrap().iter().all(|v| v.abs() < 1e-9));
        for w in traj.points.windows(2) {
            assert!(w[1].time_s > w[0].time_s);
            let v = (w[1].positions[0] - w[0].positions[0]) / (w[1].time_s - w[0].time_s);
            assert!(v.abs() <= 1.0, "{v}");
        }
        // Acceleration-bound: peak 5.7735/T².
        let lim = MotionLimits { velocity: vec![100.0; 2], acceleration: vec![1.0; 2], jerk: vec![1e4; 2] };
        let t = min_duration(&spline, &lim, 0.0);
        assert!((t - 1.02 * 5.7735f64.sqrt()).abs() < 2e-3, "{t}");
        // Jerk-bound: peak 60/T³.
        let lim = MotionLimits { velocity: vec![100.0; 2], acceleration: vec![100.0; 2], jerk: vec![1.0; 2] };
        let t = min_duration(&spline, &lim, 0.0);
        assert!((t - 1.02 * 60f64.cbrt()).abs() < 2e-3, "{t}");
    }
}
