//! The fit: robust (Huber IRLS + residual gate) minimisation of the reprojection error with a crate
//! optimiser, Levenberg-Marquardt (`levenberg-marquardt`, trust region, dense QR) or L-BFGS-B
//! (`rcompat-lbfgsb`, bounds around the initial estimate, as in the paper).

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};
use robots::KinematicTree;
use serde::{Deserialize, Serialize};

use super::error::CalibrationError;
use super::problem::{
    CalibrationData, CalibrationParams, CameraId, ReprojectionProblem, NUM_PARAMS, POSE_OFFSET,
};
use super::target::CharucoTarget;

/// Which optimiser minimises the reprojection error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Optimizer {
    /// Levenberg-Marquardt on the minimal parametrisation (the default).
    LevenbergMarquardt,
    /// L-BFGS-B on ½‖r‖² with box bounds around the initial estimate (the paper's choice).
    Lbfgsb,
}

/// Settings of [`fit`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    /// The optimiser.
    pub optimizer: Optimizer,
    /// Huber threshold on a corner's residual norm (px); beyond it the corner's weight falls as 1/|r|.
    pub huber_px: f64,
    /// Residual gate: after the first robust round a corner whose residual exceeds
    /// `max(gate_min_px, gate_factor · median residual)` is rejected (weight 0).
    pub gate_factor: f64,
    /// Lower bound of the gate (px).
    pub gate_min_px: f64,
    /// Number of reweighting rounds (each a full minimisation).
    pub rounds: usize,
    /// Cap on optimiser iterations per round (LM: residual evaluations / 100 per parameter; L-BFGS-B:
    /// iterations).
    pub max_iterations: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            optimizer: Optimizer::LevenbergMarquardt,
            huber_px: 1.0,
            gate_factor: 5.0,
            gate_min_px: 1.0,
            rounds: 3,
            max_iterations: 200,
        }
    }
}

/// Reprojection residual statistics of one camera (norms of the 2-D residual, px).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ResidualStats {
    /// Views (images) used.
    pub views: usize,
    /// Corners used (inliers).
    pub corners: usize,
    /// Corners rejected by the gate.
    pub rejected: usize,
    /// Mean residual norm (px).
    pub mean_px: f64,
    /// Root mean square of the residual norm (px; OpenCV's "RMS").
    pub rms_px: f64,
    /// Median residual norm (px).
    pub median_px: f64,
    /// Largest inlier residual norm (px).
    pub max_px: f64,
}

/// What the fit did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// The optimiser used.
    pub optimizer: Optimizer,
    /// Per camera, IR then RGB, at the solution.
    pub stats: [ResidualStats; 2],
    /// RMS residual norm over both cameras at the initial guess (px, all corners).
    pub initial_rms_px: f64,
    /// Residual (or objective) evaluations, all rounds.
    pub evaluations: usize,
    /// Jacobian (or gradient) evaluations, all rounds.
    pub jacobians: usize,
    /// Why the last round stopped, in the optimiser's words.
    pub termination: String,
    /// Whether the last round reported convergence.
    pub converged: bool,
    /// Images without a usable target (skipped, from the data).
    pub skipped_images: usize,
}

struct LmAdapter<'a> {
    problem: &'a ReprojectionProblem,
    x: DVector<f64>,
    jacobians: std::cell::Cell<usize>,
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for LmAdapter<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let r = self.problem.residuals(self.x.as_slice());
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.jacobians.set(self.jacobians.get() + 1);
        Some(self.problem.jacobian(self.x.as_slice()))
    }
}

struct RoundOutcome {
    x: DVector<f64>,
    evaluations: usize,
    jacobians: usize,
    termination: String,
    converged: bool,
}

fn minimise_lm(problem: &ReprojectionProblem, x0: &DVector<f64>, opts: &FitOptions) -> RoundOutcome {
    let adapter = LmAdapter { problem, x: x0.clone(), jacobians: std::cell::Cell::new(0) };
    let lm = LevenbergMarquardt::new().with_patience(opts.max_iterations.max(1)).with_tol(1e-10);
    let (adapter, report) = lm.minimize(adapter);
    RoundOutcome {
        x: adapter.x.clone(),
        evaluations: report.number_of_evaluations,
        jacobians: adapter.jacobians.get(),
        termination: format!("{:?}", report.termination),
        converged: report.termination.was_successful(),
    }
}

/// Box bounds of L-BFGS-B around `x0`: ±60 px focal length, ±40 px principal point, ±0.3 radial, ±0.02
/// tangential, ±0.25 rad and ±0.1 m on every pose block.
pub fn lbfgsb_bounds(x0: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let half = |j: usize| -> f64 {
        if j >= POSE_OFFSET {
            if (j - POSE_OFFSET) % 6 < 3 {
                0.25
            } else {
                0.1
            }
        } else {
            [60.0, 60.0, 40.0, 40.0, 0.3, 0.3, 0.02, 0.02][j % 8]
        }
    };
    let lo = (0..NUM_PARAMS).map(|j| x0[j] - half(j)).collect();
    let hi = (0..NUM_PARAMS).map(|j| x0[j] + half(j)).collect();
    (lo, hi)
}

fn minimise_lbfgsb(problem: &ReprojectionProblem, x0: &DVector<f64>, opts: &FitOptions) -> RoundOutcome {
    use rcompat_lbfgsb::{optim_lbfgsb_with_gradient, Bounds, OptimControl};
    let (lo, hi) = lbfgsb_bounds(x0.as_slice());
    let mut control = OptimControl::default_for_dimension(NUM_PARAMS);
    control.maxit = opts.max_iterations.max(1) * 10;
    control.factr = 10.0; // near machine precision: the problem is well scaled by parscale
    control.pgtol = 0.0;
    control.lmm = 20;
    // Typical sizes of the parameters, so the quasi-Newton model starts well scaled.
    control.parscale = (0..NUM_PARAMS)
        .map(|j| if j >= POSE_OFFSET { 1e-3 } else { [1.0, 1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-4, 1e-4][j % 8] })
        .collect();
    let evals = std::cell::Cell::new(0usize);
    let grads = std::cell::Cell::new(0usize);
    let f = |x: &[f64]| {
        evals.set(evals.get() + 1);
        let r = problem.residuals(x);
        let v = 0.5 * r.norm_squared();
        if v.is_finite() {
            v
        } else {
            f64::MAX
        }
    };
    let g = |x: &[f64]| {
        grads.set(grads.get() + 1);
        let r = problem.residuals(x);
        let j = problem.jacobian(x);
        (j.transpose() * r).as_slice().to_vec()
    };
    let bounds = match Bounds::new(lo, hi) {
        Ok(b) => b,
        Err(e) => {
            return RoundOutcome {
                x: x0.clone(),
                evaluations: 0,
                jacobians: 0,
                termination: format!("bad bounds: {e:?}"),
                converged: false,
            }
        }
    };
    match optim_lbfgsb_with_gradient(x0.as_slice().to_vec(), bounds, f, g, control) {
        Ok(res) => RoundOutcome {
            x: DVector::from_vec(res.par),
            evaluations: evals.get(),
            jacobians: grads.get(),
            termination: format!("convergence code {} {:?}", res.convergence, res.message),
            converged: res.convergence == 0,
        },
        Err(e) => RoundOutcome {
            x: x0.clone(),
            evaluations: evals.get(),
            jacobians: grads.get(),
            termination: format!("error: {e:?}"),
            converged: false,
        },
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Fits every parameter at once from the initial guess `initial` (usually the nominal rig, URDF mounting
/// and the designed target mount). Returns the estimate and a report. The tree is the robot model whose
/// `head_tilt_link` and `iiwa_flange` links the data's joint states drive.
pub fn fit(
    tree: &KinematicTree,
    target: &CharucoTarget,
    data: &CalibrationData,
    initial: CalibrationParams,
    opts: &FitOptions,
) -> Result<(CalibrationParams, FitReport), CalibrationError> {
    let mut problem = ReprojectionProblem::new(tree, target, data, initial)?;
    let mut x = problem.layout.to_vector(&initial);
    let raw0 = problem.raw_residuals(&initial);
    let n0: usize = raw0.iter().map(|b| b.len()).sum();
    let initial_rms_px =
        (raw0.iter().flatten().map(|r| r.norm_squared()).sum::<f64>() / n0.max(1) as f64).sqrt();
    let (mut evaluations, mut jacobians) = (0, 0);
    let mut last = None;
    let rounds = opts.rounds.max(1);
    for round in 0..rounds {
        let out = match opts.optimizer {
            Optimizer::LevenbergMarquardt => minimise_lm(&problem, &x, opts),
            Optimizer::Lbfgsb => minimise_lbfgsb(&problem, &x, opts),
        };
        evaluations += out.evaluations;
        jacobians += out.jacobians;
        if out.x.iter().any(|v| !v.is_finite()) {
            return Err(CalibrationError::FitFailed(format!("non-finite parameters ({})", out.termination)));
        }
        x = out.x.clone();
        last = Some(out);
        if round + 1 == rounds {
            break;
        }
        // Reweight: Huber on the residual norm; after the first round, also gate gross outliers.
        let p = problem.layout.from_vector(x.as_slice());
        let raw = problem.raw_residuals(&p);
        let mut norms: Vec<f64> = raw.iter().flatten().map(|r| r.norm()).collect();
        let gate = (opts.gate_factor * median(&mut norms)).max(opts.gate_min_px);
        for (b, res) in problem.blocks.iter_mut().zip(&raw) {
            for (w, r) in b.weight.iter_mut().zip(res) {
                let n = r.norm();
                *w = if round >= 1 && n > gate {
                    0.0
                } else if n > opts.huber_px {
                    opts.huber_px / n
                } else {
                    1.0
                };
            }
        }
    }
    let last = last.ok_or_else(|| CalibrationError::FitFailed("no round ran".into()))?;
    let params = problem.layout.from_vector(x.as_slice());
    let stats = residual_stats(&problem, &params);
    Ok((
        params,
        FitReport {
            optimizer: opts.optimizer,
            stats,
            initial_rms_px,
            evaluations,
            jacobians,
            termination: last.termination,
            converged: last.converged,
            skipped_images: data.skipped_images,
        },
    ))
}

fn residual_stats(problem: &ReprojectionProblem, p: &CalibrationParams) -> [ResidualStats; 2] {
    let raw = problem.raw_residuals(p);
    let mut out = [ResidualStats::default(); 2];
    for cam in CameraId::ALL {
        let mut norms = Vec::new();
        let s = &mut out[cam.index()];
        for (b, res) in problem.blocks.iter().zip(&raw) {
            if b.camera != cam {
                continue;
            }
            s.views += 1;
            for (w, r) in b.weight.iter().zip(res) {
                if *w == 0.0 {
                    s.rejected += 1;
                } else {
                    norms.push(r.norm());
                }
            }
        }
        s.corners = norms.len();
        if !norms.is_empty() {
            let n = norms.len() as f64;
            s.mean_px = norms.iter().sum::<f64>() / n;
            s.rms_px = (norms.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
            s.max_px = norms.iter().cloned().fold(0.0, f64::max);
            s.median_px = median(&mut norms);
        }
    }
    out
}
