//! A clarabel QP with a fixed sparsity structure, set up once and then updated in place every step.
//!
//! Clarabel's setup (KKT assembly, AMD ordering, symbolic factorisation) costs as much as a whole small solve,
//! so the differential-IK QP keeps one solver and only overwrites the numeric values of P, q, A and b
//! (`update_P`/`update_A`/...) between calls. That requires a constant structure: every entry that may ever
//! be non-zero is stored, explicitly zero when unused, and presolve/equilibration (which would change or
//! rescale the stored problem) are off.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use crate::error::PlanningError;

/// Triangular-upper sparsity for P and full sparsity for A, column by column (row indices ascending).
pub(crate) struct QpStructure {
    /// Number of variables.
    pub n: usize,
    /// Number of constraint rows.
    pub m: usize,
    /// For each column of P, the rows stored (only `row <= col`).
    pub p_cols: Vec<Vec<usize>>,
    /// For each column of A, the rows stored.
    pub a_cols: Vec<Vec<usize>>,
    /// Cones, in row order (their dimensions sum to m).
    pub cones: Vec<SupportedConeT<f64>>,
}

/// The QP `min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ cones`, with its values editable in place.
pub(crate) struct FixedQp {
    p: CscMatrix<f64>,
    a: CscMatrix<f64>,
    /// Linear cost.
    pub q: Vec<f64>,
    /// Constraint right-hand side.
    pub b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    settings: DefaultSettings<f64>,
    solver: Option<DefaultSolver<f64>>,
}

fn csc_from_cols(m: usize, cols: &[Vec<usize>]) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(cols.len() + 1);
    let mut rowval = Vec::new();
    colptr.push(0);
    for c in cols {
        debug_assert!(c.windows(2).all(|w| w[0] < w[1]), "rows must ascend");
        rowval.extend_from_slice(c);
        colptr.push(rowval.len());
    }
    let nnz = rowval.len();
    CscMatrix::new(m, cols.len(), colptr, rowval, vec![0.0; nnz])
}

impl FixedQp {
    /// Allocates the problem for a structure; values start at zero.
    pub fn new(s: &QpStructure) -> FixedQp {
        let settings = DefaultSettings::<f64> {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            // Our rows are already well scaled (rad/s, m/s), and equilibration factors would stay frozen at the
            // first problem's values anyway once we update in place.
            equilibrate_enable: false,
            max_iter: 60,
            tol_gap_abs: 1e-7,
            tol_gap_rel: 1e-7,
            tol_feas: 1e-7,
            tol_ktratio: 1e-6,
            // The KKT systems here are tiny and well conditioned; iterative refinement costs ~1/3 of the solve
            // time and changed no solution beyond 1e-9 in the tests.
            iterative_refinement_enable: false,
            ..Default::default()
        };
        FixedQp {
            p: csc_from_cols(s.n, &s.p_cols),
            a: csc_from_cols(s.m, &s.a_cols),
            q: vec![0.0; s.n],
            b: vec![0.0; s.m],
            cones: s.cones.clone(),
            settings,
            solver: None,
        }
    }

    /// The stored values of P, column-major in the structure's order.
    pub fn p_values(&mut self) -> &mut [f64] {
        &mut self.p.nzval
    }

    /// The stored values of A, column-major in the structure's order.
    pub fn a_values(&mut self) -> &mut [f64] {
        &mut self.a.nzval
    }

    /// Solves with the current values. Returns the status and iteration count; the primal solution is then in
    /// [`FixedQp::x`].
    pub fn solve(&mut self) -> Result<(SolverStatus, u32), PlanningError> {
        match &mut self.solver {
            None => {
                let solver = DefaultSolver::new(
                    &self.p,
                    &self.q,
                    &self.a,
                    &self.b,
                    &self.cones,
                    self.settings.clone(),
                )
                .map_err(|e| PlanningError::QpSetup(e.to_string()))?;
                self.solver = Some(solver);
            }
            Some(solver) => {
                solver
                    .update_data(&self.p.nzval, &self.q, &self.a.nzval, &self.b)
                    .map_err(|e| PlanningError::QpSetup(e.to_string()))?;
            }
        }
        // Just filled above.
        let solver = self.solver.as_mut().expect("solver exists");
        solver.solve();
        Ok((solver.solution.status, solver.solution.iterations))
    }

    /// Primal solution of the last solve.
    pub fn x(&self) -> &[f64] {
        self.solver.as_ref().map(|s| &s.solution.x[..]).unwrap_or(&[])
    }
}
