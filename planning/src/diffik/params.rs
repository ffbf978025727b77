//! Parameters of the differential-IK QP (documented defaults).

use crate::kinematics::SerialChain;

/// How the desired spatial velocity enters the QP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TaskMode {
    /// Drake's formulation: `J v = α V`, `0 ≤ α ≤ 1`, maximise `α`. The tool moves exactly along `V` (only
    /// slower when constraints bind); near an obstacle it slows down and stops rather than leave the line.
    ScaledVelocity,
    /// Least squares: minimise `weight·|J v − V|² + |v − v_nominal|²_(small)`. The tool may leave the commanded
    /// direction to slide around obstacles and joint limits; used to approach targets behind obstacles.
    Weighted {
        /// Weight of the task error relative to the posture term (dimensionless).
        weight: f64,
    },
}

/// Collision velocity damper: for every robot–obstacle (or non-adjacent link–link) pair closer than
/// `d_influence`, the QP enforces `ḋ ≥ −ξ (d − d_safe)/(d_influence − d_safe)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DamperParams {
    /// ξ: approach speed allowed at `d_influence` (m/s). Default 0.5 m/s.
    pub xi: f64,
    /// Distance that must not be crossed (m). Default 0.01 m.
    pub d_safe: f64,
    /// Distance at which pairs enter the QP (m). Default 0.10 m.
    pub d_influence: f64,
}

impl Default for DamperParams {
    fn default() -> Self {
        DamperParams { xi: 0.5, d_safe: 0.01, d_influence: 0.10 }
    }
}

/// Parameters of [`crate::diffik::DiffIk`]. All per-joint vectors are in chain `q` order.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffIkParams {
    /// Control period (s): position limits are enforced over `q + v dt`, acceleration over `(v − v_prev)/dt`.
    pub dt: f64,
    /// Lower position limits (rad).
    pub q_lower: Vec<f64>,
    /// Upper position limits (rad).
    pub q_upper: Vec<f64>,
    /// Lower velocity limits (rad/s).
    pub v_lower: Vec<f64>,
    /// Upper velocity limits (rad/s).
    pub v_upper: Vec<f64>,
    /// Acceleration limits (rad/s², symmetric), or `None` for no acceleration constraint.
    pub a_max: Option<Vec<f64>>,
    /// Nominal posture the null-space term pulls towards (rad).
    pub q_nominal: Vec<f64>,
    /// Posture gain K (1/s): the nominal joint velocity is `K (q_nominal − q)`. Default 1.0.
    pub posture_gain: f64,
    /// Weight on the progress variable α (Drake uses 100). Default 100.
    pub alpha_weight: f64,
    /// Damping λ of the null-space projector `I − Jᵀ(JJᵀ + λ²I)⁻¹J` (keeps it bounded at singularities).
    /// Default 1e-3.
    pub singular_damping: f64,
    /// How the task velocity enters. Default [`TaskMode::ScaledVelocity`].
    pub task: TaskMode,
    /// Collision damper constants.
    pub damper: DamperParams,
    /// Number of collision-constraint slots in the QP (its structure is fixed so the solver is reused); the
    /// closest pairs fill them. Default 16.
    pub max_collision_rows: usize,
    /// α below this counts as [`crate::diffik::DiffIkStatus::Stuck`]. Default 1e-3.
    pub stuck_alpha: f64,
}

impl DiffIkParams {
    /// Defaults for a chain: its position and velocity limits, acceleration limit 10 rad/s² per joint,
    /// nominal posture the middle of the range.
    pub fn for_chain(chain: &SerialChain, dt: f64) -> DiffIkParams {
        let q_lower = chain.lower();
        let q_upper = chain.upper();
        let v = chain.velocity_limits();
        let q_nominal = q_lower.iter().zip(&q_upper).map(|(l, u)| 0.5 * (l + u)).collect();
        DiffIkParams {
            dt,
            q_lower,
            q_upper,
            v_lower: v.iter().map(|x| -x).collect(),
            v_upper: v,
            a_max: Some(vec![10.0; chain.dof()]),
            q_nominal,
            posture_gain: 1.0,
            alpha_weight: 100.0,
            singular_damping: 1e-3,
            task: TaskMode::ScaledVelocity,
            damper: DamperParams::default(),
            max_collision_rows: 16,
            stuck_alpha: 1e-3,
        }
    }

    /// Number of joints these parameters describe.
    pub fn dof(&self) -> usize {
        self.q_lower.len()
    }
}
