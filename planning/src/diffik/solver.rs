//! The differential-IK step: one QP per control period.
//!
//! Scaled-velocity mode (Drake's `DoDifferentialInverseKinematics`), variables `x = [v; α]`:
//!
//! ```text
//! min  −w_α α + |N (v − K (q_nom − q))|²          N = I − Jᵀ(JJᵀ + λ²I)⁻¹J (null-space projector)
//! s.t. J v = α V,  0 ≤ α ≤ 1
//!      max(v_min, (q_min − q)/dt, v_prev − a dt) ≤ v ≤ min(v_max, (q_max − q)/dt, v_prev + a dt)
//!      −g_k·v ≤ ξ (d_k − d_safe)/(d_infl − d_safe)      for the closest pairs k (velocity dampers)
//! ```
//!
//! Weighted mode replaces the equality by the cost `w |J v − V|²` (variables `x = v`).

use clarabel::solver::{SolverStatus, SupportedConeT};
use nalgebra::{Matrix6, Matrix6xX, Vector6};

use super::params::{DiffIkParams, TaskMode};
use super::qp::{FixedQp, QpStructure};
use super::rows::DistanceRows;
use crate::error::PlanningError;

/// Outcome of one differential-IK step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiffIkStatus {
    /// The QP was solved; `v` follows the command (scaled by α in scaled mode).
    Solved,
    /// Solved, but α < `stuck_alpha`: constraints stop the commanded motion (Drake's `kStuck`).
    Stuck,
    /// No feasible velocity (or a solver failure); `v` is zero.
    NoSolution,
}

/// Result details of [`DiffIk::solve`] (the velocity itself goes into the caller's buffer).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiffIkOutcome {
    /// Status.
    pub status: DiffIkStatus,
    /// Progress along the commanded velocity (scaled mode; 1 in weighted mode).
    pub alpha: f64,
    /// Interior-point iterations taken.
    pub iterations: u32,
    /// Distance rows that entered the QP (the closest, at most `max_collision_rows`).
    pub collision_rows_used: usize,
    /// True when the acceleration limits had to be dropped to find a feasible step.
    pub dropped_acceleration_limits: bool,
}

/// Reusable differential-IK solver for one chain (fixed joint count, fixed QP structure).
pub struct DiffIk {
    params: DiffIkParams,
    /// One QP per number of active distance rows (0..=max), built on first use: empty slots would cost as
    /// much as used ones in every interior-point iteration.
    qps: Vec<Option<FixedQp>>,
    n: usize,
    // Scratch (no allocation per step).
    nullspace: Vec<f64>,
    nn: Vec<f64>,
    v_nom: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    order: Vec<usize>,
}

/// Row layout helpers.
impl DiffIk {
    fn scaled(&self) -> bool {
        matches!(self.params.task, TaskMode::ScaledVelocity)
    }
    /// First row of the box constraints.
    fn box_row(&self) -> usize {
        if self.scaled() {
            6
        } else {
            0
        }
    }
    /// First collision row.
    fn coll_row(&self) -> usize {
        self.box_row() + 2 * self.n + if self.scaled() { 2 } else { 0 }
    }
}

fn structure(n: usize, k: usize, scaled: bool) -> QpStructure {
    let nv = if scaled { n + 1 } else { n };
    let mut p_cols: Vec<Vec<usize>> = (0..n).map(|j| (0..=j).collect()).collect();
    if scaled {
        p_cols.push(vec![n]);
    }
    let box_row = if scaled { 6 } else { 0 };
    let coll_row = box_row + 2 * n + if scaled { 2 } else { 0 };
    let m = coll_row + k;
    let mut a_cols = Vec::with_capacity(nv);
    for j in 0..n {
        let mut rows: Vec<usize> = if scaled { (0..6).collect() } else { Vec::new() };
        rows.push(box_row + j);
        rows.push(box_row + n + j);
        rows.extend(coll_row..coll_row + k);
        a_cols.push(rows);
    }
    if scaled {
        let mut rows: Vec<usize> = (0..6).collect();
        rows.push(box_row + 2 * n);
        rows.push(box_row + 2 * n + 1);
        a_cols.push(rows);
    }
    let mut cones = Vec::new();
    if scaled {
        cones.push(SupportedConeT::ZeroConeT(6));
    }
    cones.push(SupportedConeT::NonnegativeConeT(m - box_row));
    QpStructure { n: nv, m, p_cols, a_cols, cones }
}

impl DiffIk {
    /// Builds the solver. The QP structure depends on the joint count, the task mode and
    /// `max_collision_rows`; the other parameters can be changed later with [`DiffIk::params_mut`].
    ///
    /// # Errors
    /// [`PlanningError::Dimension`] if the per-joint vectors disagree in length.
    pub fn new(params: DiffIkParams) -> Result<DiffIk, PlanningError> {
        let n = params.dof();
        let check = |what: &str, len: usize| {
            if len == n {
                Ok(())
            } else {
                Err(PlanningError::Dimension { what: what.into(), expected: n, got: len })
            }
        };
        check("q_upper", params.q_upper.len())?;
        check("v_lower", params.v_lower.len())?;
        check("v_upper", params.v_upper.len())?;
        check("q_nominal", params.q_nominal.len())?;
        if let Some(a) = &params.a_max {
            check("a_max", a.len())?;
        }
        let k = params.max_collision_rows;
        Ok(DiffIk {
            params,
            qps: (0..=k).map(|_| None).collect(),
            n,
            nullspace: vec![0.0; n * n],
            nn: vec![0.0; n * n],
            v_nom: vec![0.0; n],
            lo: vec![0.0; n],
            hi: vec![0.0; n],
            order: Vec::with_capacity(64),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &DiffIkParams {
        &self.params
    }

    /// Mutable parameters. Do not change the task mode's kind, `max_collision_rows` or the joint count here
    /// (they fix the QP structure; build a new solver instead).
    pub fn params_mut(&mut self) -> &mut DiffIkParams {
        &mut self.params
    }

    /// One step: the joint velocity `v_out` (rad/s) that best realises the spatial velocity `v_desired`
    /// (linear m/s in rows 0..3, angular rad/s in rows 3..6, same frame as `jacobian`) at configuration `q`,
    /// given the previous velocity `v_prev` (rad/s) and the distance rows of close pairs.
    ///
    /// # Errors
    /// [`PlanningError::Dimension`] on wrong lengths; [`PlanningError::QpSetup`] if clarabel rejects the
    /// problem data.
    pub fn solve(
        &mut self,
        q: &[f64],
        v_prev: &[f64],
        jacobian: &Matrix6xX<f64>,
        v_desired: &Vector6<f64>,
        rows: &DistanceRows,
        v_out: &mut [f64],
    ) -> Result<DiffIkOutcome, PlanningError> {
        let n = self.n;
        for (what, len) in [("q", q.len()), ("v_prev", v_prev.len()), ("v_out", v_out.len())] {
            if len != n {
                return Err(PlanningError::Dimension { what: what.into(), expected: n, got: len });
            }
        }
        if jacobian.ncols() != n {
            return Err(PlanningError::Dimension {
                what: "jacobian columns".into(),
                expected: n,
                got: jacobian.ncols(),
            });
        }
        if !rows.is_empty() && rows.dof() != n {
            return Err(PlanningError::Dimension {
                what: "distance rows".into(),
                expected: n,
                got: rows.dof(),
            });
        }
        // Choose the closest rows when there are more than slots.
        let k_max = self.params.max_collision_rows;
        self.order.clear();
        self.order.extend(0..rows.len());
        if rows.len() > k_max {
            if k_max > 0 {
                self.order.select_nth_unstable_by(k_max - 1, |&a, &b| {
                    rows.distance(a).total_cmp(&rows.distance(b))
                });
            }
            self.order.truncate(k_max);
        }
        let used = self.order.len();
        let scaled = self.scaled();
        let mut qp = self.qps[used].take().unwrap_or_else(|| FixedQp::new(&structure(n, used, scaled)));
        self.fill_cost(&mut qp, q, jacobian, v_desired);
        self.fill_constraints(&mut qp, jacobian, v_desired, rows);
        let mut dropped = false;
        self.fill_bounds(&mut qp, q, v_prev, true);
        let mut result = qp.solve();
        if matches!(result, Ok((s, _)) if !ok(s)) && self.params.a_max.is_some() {
            // Typically a large v_prev with a tight acceleration box that contradicts the other rows.
            dropped = true;
            let iters0 = result.as_ref().map(|r| r.1).unwrap_or(0);
            self.fill_bounds(&mut qp, q, v_prev, false);
            result = qp.solve().map(|(s, i)| (s, i + iters0));
        }
        let outcome = self.finish(&qp, result, v_desired, used, dropped, v_out);
        self.qps[used] = Some(qp);
        outcome
    }

    fn finish(
        &self,
        qp: &FixedQp,
        result: Result<(SolverStatus, u32), PlanningError>,
        v_desired: &Vector6<f64>,
        used: usize,
        dropped: bool,
        v_out: &mut [f64],
    ) -> Result<DiffIkOutcome, PlanningError> {
        let n = self.n;
        let (status, iters) = result?;
        if !ok(status) {
            v_out.fill(0.0);
            return Ok(DiffIkOutcome {
                status: DiffIkStatus::NoSolution,
                alpha: 0.0,
                iterations: iters,
                collision_rows_used: used,
                dropped_acceleration_limits: dropped,
            });
        }
        let x = qp.x();
        for i in 0..n {
            // Interior-point solutions sit a hair inside/outside the box; clip to the exact bounds.
            v_out[i] = x[i].clamp(self.lo[i], self.hi[i]);
        }
        let alpha = if self.scaled() { x[n].clamp(0.0, 1.0) } else { 1.0 };
        let stuck = self.scaled() && alpha < self.params.stuck_alpha && v_desired.norm() > 1e-12;
        Ok(DiffIkOutcome {
            status: if stuck { DiffIkStatus::Stuck } else { DiffIkStatus::Solved },
            alpha,
            iterations: iters,
            collision_rows_used: used,
            dropped_acceleration_limits: dropped,
        })
    }

    /// Null-space projector and P, q of the cost.
    fn fill_cost(&mut self, qp: &mut FixedQp, q: &[f64], jac: &Matrix6xX<f64>, v_desired: &Vector6<f64>) {
        let n = self.n;
        let lam2 = self.params.singular_damping * self.params.singular_damping;
        let mut m: Matrix6<f64> = jac * jac.transpose();
        for i in 0..6 {
            m[(i, i)] += lam2;
        }
        // Always SPD thanks to the damping; fall back to identity if the Jacobian is non-finite.
        let minv = m.cholesky().map(|c| c.inverse()).unwrap_or_else(Matrix6::identity);
        // N = I − Jᵀ M⁻¹ J (symmetric).
        let mj: Matrix6xX<f64> = minv * jac;
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for r in 0..6 {
                    s += jac[(r, i)] * mj[(r, j)];
                }
                self.nullspace[i * n + j] = if i == j { 1.0 - s } else { -s };
            }
        }
        for i in 0..n {
            self.v_nom[i] = self.params.posture_gain * (self.params.q_nominal[i] - q[i]);
        }
        let scaled = self.scaled();
        let w_task = match self.params.task {
            TaskMode::Weighted { weight } => weight,
            TaskMode::ScaledVelocity => 0.0,
        };
        // Small Tikhonov term keeps P strictly positive definite (N has rank n − 6 for a 6-D task).
        let eps = 1e-6;
        let mu = if scaled { eps } else { 1e-4 * w_task.max(1.0) };
        // NᵀN, once.
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    s += self.nullspace[k * n + i] * self.nullspace[k * n + j];
                }
                self.nn[i * n + j] = s;
            }
        }
        let nn = &self.nn;
        let pv = qp.p_values();
        let mut idx = 0;
        for j in 0..n {
            for i in 0..=j {
                let mut s = nn[i * n + j];
                if !scaled {
                    let mut t = 0.0;
                    for r in 0..6 {
                        t += jac[(r, i)] * jac[(r, j)];
                    }
                    s += w_task * t;
                }
                if i == j {
                    s += mu;
                }
                pv[idx] = 2.0 * s;
                idx += 1;
            }
        }
        if scaled {
            pv[idx] = 2.0 * eps;
        }
        // q = −2 NᵀN v_nom (− 2 w Jᵀ V in weighted mode), − w_α for α.
        for i in 0..n {
            let mut s = 0.0;
            for k in 0..n {
                s += nn[i * n + k] * self.v_nom[k];
            }
            let mut t = 0.0;
            if !scaled {
                for r in 0..6 {
                    t += jac[(r, i)] * v_desired[r];
                }
            }
            qp.q[i] = -2.0 * s - 2.0 * w_task * t;
        }
        if scaled {
            qp.q[n] = -self.params.alpha_weight;
        }
    }

    /// A values (Jacobian, −V, box identities, distance gradients) and the collision part of b.
    fn fill_constraints(
        &self,
        qp: &mut FixedQp,
        jac: &Matrix6xX<f64>,
        v_desired: &Vector6<f64>,
        rows: &DistanceRows,
    ) {
        let n = self.n;
        let k = self.order.len();
        let scaled = self.scaled();
        let av = qp.a_values();
        let mut idx = 0;
        for j in 0..n {
            if scaled {
                for r in 0..6 {
                    av[idx] = jac[(r, j)];
                    idx += 1;
                }
            }
            av[idx] = 1.0;
            av[idx + 1] = -1.0;
            idx += 2;
            for slot in 0..k {
                av[idx] = -rows.gradient(self.order[slot])[j];
                idx += 1;
            }
        }
        if scaled {
            for r in 0..6 {
                av[idx] = -v_desired[r];
                idx += 1;
            }
            av[idx] = 1.0;
            av[idx + 1] = -1.0;
        }
        let d = self.params.damper;
        let c0 = self.coll_row();
        for slot in 0..k {
            let rhs = d.xi * (rows.distance(self.order[slot]) - d.d_safe) / (d.d_influence - d.d_safe);
            // In scaled mode v = 0 must stay feasible (the task equality may forbid any escape motion).
            qp.b[c0 + slot] = if scaled { rhs.max(0.0) } else { rhs };
        }
        if scaled {
            let b0 = self.box_row();
            qp.b[..6].fill(0.0);
            qp.b[b0 + 2 * n] = 1.0;
            qp.b[b0 + 2 * n + 1] = 0.0;
        }
    }

    /// Velocity box from position, velocity and (optionally) acceleration limits.
    fn fill_bounds(&mut self, qp: &mut FixedQp, q: &[f64], v_prev: &[f64], with_accel: bool) {
        let p = &self.params;
        let dt = p.dt;
        for i in 0..self.n {
            let mut lo = p.v_lower[i].max((p.q_lower[i] - q[i]) / dt);
            let mut hi = p.v_upper[i].min((p.q_upper[i] - q[i]) / dt);
            if with_accel {
                if let Some(a) = &p.a_max {
                    lo = lo.max(v_prev[i] - a[i] * dt);
                    hi = hi.min(v_prev[i] + a[i] * dt);
                }
            }
            if lo > hi {
                // Outside the position range (or an acceleration box away from it): move back as fast as the
                // velocity limit allows, never further out.
                let back = if q[i] < p.q_lower[i] { hi } else { lo };
                lo = back.clamp(p.v_lower[i], p.v_upper[i]);
                hi = lo;
            }
            self.lo[i] = lo;
            self.hi[i] = hi;
        }
        let b0 = self.box_row();
        let n = self.n;
        for i in 0..n {
            qp.b[b0 + i] = self.hi[i];
            qp.b[b0 + n + i] = -self.lo[i];
        }
    }
}

fn ok(s: SolverStatus) -> bool {
    matches!(s, SolverStatus::Solved | SolverStatus::AlmostSolved)
}
