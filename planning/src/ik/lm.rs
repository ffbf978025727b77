//! Levenberg–Marquardt pose IK on a [`SerialChain`].
//!
//! Each iteration solves `(JᵀJ + λ I) Δq = Jᵀ e` for the 6-D pose error `e` (position in m, rotation vector
//! in rad, both in the chain base frame), takes the step if it lowers `|e|²` (then λ shrinks) or rejects it
//! (λ grows), and projects `q` back into the joint limits. When an attempt stalls, the next one starts from a
//! seeded random configuration inside the limits.

use nalgebra::{Isometry3, Matrix6xX, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::cholesky::cholesky_solve_in_place;
use crate::error::PlanningError;
use crate::kinematics::SerialChain;

/// IK parameters (documented defaults).
#[derive(Clone, Debug, PartialEq)]
pub struct IkParams {
    /// Position tolerance (m). Default 1e-6 m.
    pub position_tolerance: f64,
    /// Rotation tolerance (rad). Default 1e-6 rad.
    pub angle_tolerance: f64,
    /// Iterations per attempt. Default 60.
    pub max_iterations: usize,
    /// Attempts from random starts after the seeded one. Default 40.
    pub max_restarts: usize,
    /// Initial damping λ. Default 1e-3.
    pub initial_damping: f64,
    /// Seed of the restart configurations (same seed and target, same answer). Default 0.
    pub seed: u64,
}

impl Default for IkParams {
    fn default() -> Self {
        IkParams {
            position_tolerance: 1e-6,
            angle_tolerance: 1e-6,
            max_iterations: 60,
            max_restarts: 40,
            initial_damping: 1e-3,
            seed: 0,
        }
    }
}

/// An IK answer.
#[derive(Clone, Debug, PartialEq)]
pub struct IkSolution {
    /// Joint positions (rad), within the limits.
    pub q: Vec<f64>,
    /// Distance between the reached and the target tip position (m).
    pub position_error: f64,
    /// Angle between the reached and the target tip orientation (rad).
    pub angle_error: f64,
    /// Total LM iterations over all attempts.
    pub iterations: usize,
    /// Attempts started from random configurations (0 = the seed worked).
    pub restarts: usize,
}

/// Pose error `[p_target − p; log(R_target Rᵀ)]` (m, rad), base frame.
pub fn pose_error(target: &Isometry3<f64>, current: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// Reusable IK solver for one chain (owns its scratch buffers).
pub struct IkSolver {
    chain: SerialChain,
    params: IkParams,
    frames: Vec<Isometry3<f64>>,
    jac: Matrix6xX<f64>,
    normal: Vec<f64>,
    rhs: Vec<f64>,
    q: Vec<f64>,
    q_try: Vec<f64>,
}

impl IkSolver {
    /// A solver for `chain`.
    pub fn new(chain: SerialChain, params: IkParams) -> IkSolver {
        let n = chain.dof();
        IkSolver {
            chain,
            params,
            frames: vec![Isometry3::identity(); n],
            jac: Matrix6xX::zeros(n),
            normal: vec![0.0; n * n],
            rhs: vec![0.0; n],
            q: vec![0.0; n],
            q_try: vec![0.0; n],
        }
    }

    /// The chain.
    pub fn chain(&self) -> &SerialChain {
        &self.chain
    }

    /// The parameters.
    pub fn params(&self) -> &IkParams {
        &self.params
    }

    /// Mutable parameters.
    pub fn params_mut(&mut self) -> &mut IkParams {
        &mut self.params
    }

    /// Solves for `T_base_tip = target` starting from `q_seed` (clamped into the limits), then from random
    /// configurations.
    ///
    /// # Errors
    /// [`PlanningError::Dimension`] if `q_seed` has the wrong length; [`PlanningError::IkFailed`] with the best
    /// errors reached when no attempt meets the tolerances.
    pub fn solve(&mut self, target: &Isometry3<f64>, q_seed: &[f64]) -> Result<IkSolution, PlanningError> {
        let n = self.chain.dof();
        if q_seed.len() != n {
            return Err(PlanningError::Dimension { what: "IK seed".into(), expected: n, got: q_seed.len() });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.params.seed);
        let mut best: Option<(f64, f64, f64, Vec<f64>)> = None;
        let mut iterations = 0;
        for attempt in 0..=self.params.max_restarts {
            if attempt == 0 {
                self.q.copy_from_slice(q_seed);
                self.chain.clamp(&mut self.q);
            } else {
                for (k, j) in self.chain.joints.iter().enumerate() {
                    self.q[k] = rng.random_range(j.lower..=j.upper);
                }
            }
            let (pe, ae, it) = self.attempt(target);
            iterations += it;
            if pe <= self.params.position_tolerance && ae <= self.params.angle_tolerance {
                return Ok(IkSolution {
                    q: self.q.clone(),
                    position_error: pe,
                    angle_error: ae,
                    iterations,
                    restarts: attempt,
                });
            }
            let score = pe + 0.1 * ae;
            if best.as_ref().is_none_or(|b| score < b.0) {
                best = Some((score, pe, ae, self.q.clone()));
            }
        }
        let (_, pe, ae, _) = best.unwrap_or((f64::INFINITY, f64::INFINITY, f64::INFINITY, vec![]));
        Err(PlanningError::IkFailed { what: "pose target".into(), pos_err_m: pe, angle_err_rad: ae })
    }

    /// One LM run from `self.q`; returns (position error, angle error, iterations).
    fn attempt(&mut self, target: &Isometry3<f64>) -> (f64, f64, usize) {
        let n = self.chain.dof();
        let mut lambda = self.params.initial_damping;
        let mut tip = self.chain.fk_jacobian_into(&self.q, &mut self.frames, &mut self.jac);
        let mut e = pose_error(target, &tip);
        let mut cost = e.norm_squared();
        let mut it = 0;
        while it < self.params.max_iterations {
            let pe = e.fixed_rows::<3>(0).norm();
            let ae = e.fixed_rows::<3>(3).norm();
            if pe <= self.params.position_tolerance && ae <= self.params.angle_tolerance {
                return (pe, ae, it);
            }
            it += 1;
            // Normal equations JᵀJ + λ I, right-hand side Jᵀ e.
            for i in 0..n {
                for j in 0..=i {
                    let mut s = 0.0;
                    for r in 0..6 {
                        s += self.jac[(r, i)] * self.jac[(r, j)];
                    }
                    self.normal[i * n + j] = s;
                    self.normal[j * n + i] = s;
                }
                self.normal[i * n + i] += lambda;
                let mut s = 0.0;
                for r in 0..6 {
                    s += self.jac[(r, i)] * e[r];
                }
                self.rhs[i] = s;
            }
            if !cholesky_solve_in_place(&mut self.normal, &mut self.rhs, n) {
                lambda *= 10.0;
                continue;
            }
            for i in 0..n {
                self.q_try[i] = self.q[i] + self.rhs[i];
            }
            self.chain.clamp(&mut self.q_try);
            let tip_try = self.chain.fk(&self.q_try);
            let e_try = pose_error(target, &tip_try);
            let cost_try = e_try.norm_squared();
            if cost_try < cost {
                self.q.copy_from_slice(&self.q_try);
                tip = self.chain.fk_jacobian_into(&self.q, &mut self.frames, &mut self.jac);
                e = pose_error(target, &tip);
                cost = cost_try;
                lambda = (lambda * 0.3).max(1e-9);
            } else {
                lambda *= 10.0;
                if lambda > 1e4 {
                    break; // stalled (local minimum or pinned at a limit): restart
                }
            }
        }
        (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm(), it)
    }
}
