//! ICP parameters and results.

use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

/// The error ICP minimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum IcpMethod {
    /// Sum of squared point distances; closed-form weighted Kabsch step each iteration.
    PointToPoint,
    /// Sum of squared distances to the target point's tangent plane; one 6x6 Gauss-Newton step each iteration
    /// (needs target normals). Converges in far fewer iterations on smooth surfaces.
    PointToPlane,
}

/// Robust weighting of a correspondence by its residual `r` (metres; point-to-plane: distance to the plane,
/// point-to-point: distance between the points).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum RobustKernel {
    /// Weight 1 (plain least squares).
    None,
    /// Huber: weight 1 for |r| <= k_m, k_m / |r| beyond.
    Huber {
        /// Threshold, metres.
        k_m: f64,
    },
    /// Tukey biweight: (1 - (r/c_m)²)² for |r| < c_m, 0 beyond.
    Tukey {
        /// Cut-off, metres.
        c_m: f64,
    },
}

impl RobustKernel {
    /// The weight of a residual of `r` metres.
    #[inline]
    pub fn weight(&self, r: f64) -> f64 {
        match *self {
            RobustKernel::None => 1.0,
            RobustKernel::Huber { k_m } => {
                let a = r.abs();
                if a <= k_m {
                    1.0
                } else {
                    k_m / a
                }
            }
            RobustKernel::Tukey { c_m } => {
                let t = r / c_m;
                if t.abs() >= 1.0 {
                    0.0
                } else {
                    let u = 1.0 - t * t;
                    u * u
                }
            }
        }
    }
}

/// Parameters of one ICP run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IcpParams {
    /// Error minimised.
    pub method: IcpMethod,
    /// A source point and its nearest target point form a correspondence only when they are at most this far
    /// apart (metres, Euclidean, at the current pose).
    pub max_correspondence_m: f64,
    /// Upper bound on iterations (each: one nearest-neighbour pass and one pose update).
    pub max_iterations: usize,
    /// Stop when the inlier fraction changes by less than this (absolute, 0..1) between consecutive
    /// iterations ... (Open3D's `relative_fitness`, which is in fact an absolute difference)
    pub min_fraction_change: f64,
    /// ... and the inlier RMSE by less than this, metres (Open3D's `relative_rmse`, likewise absolute).
    pub min_rmse_change_m: f64,
    /// Also stop when the pose update moves less than this (metres, translation at the source centroid).
    pub min_step_m: f64,
    /// ... and rotates less than this (radians).
    pub min_step_rad: f64,
    /// Each iteration drops this fraction (0..1) of the correspondences with the largest distances before the
    /// update (trimmed ICP). 0 keeps all.
    pub trim_fraction: f64,
    /// Robust weights on the residuals.
    pub robust: RobustKernel,
    /// Use approximate nearest neighbours (kd-tree descent only) for correspondences; the reported metrics are
    /// still exact. For coarse stages, where a near-nearest point is as good a pull as the nearest.
    pub approximate_nearest: bool,
    /// Coarse start: approximate nearest neighbours (as `approximate_nearest`) until a pose update moves every
    /// source point by less than this (metres, a bound from the update's translation and angle), exact ones
    /// from then on; the stop test compares exact passes only. Far from the solution an approximate neighbour
    /// pulls as well as the nearest and costs a fraction of an exact search. 0: exact from the first pass.
    #[serde(default)]
    pub approximate_until_step_m: f64,
    /// During the coarse start (`approximate_until_step_m`), associate projectively when the target has a view
    /// ([`super::IcpTarget::with_view`], e.g. a ray-cast candidate's render camera): each source point is paired
    /// with the nearest target point among those seen in the 3x3 pixels about its projection, an O(1) lookup
    /// instead of a kd-tree descent, and the pair seeds the exact search that follows (as its hint). Targets
    /// without a view use the kd-tree descent. The exact passes and the stop test are unchanged.
    #[serde(default)]
    pub projective_coarse: bool,
    /// During the coarse start, use at most this many source points (an even stride over them): far from the
    /// solution a few thousand points pull as well as all of them. 0 (default): all.
    #[serde(default)]
    pub coarse_max_points: usize,
    /// Anderson acceleration of the iteration with this many previous iterates (0: off): each pose is the
    /// combination of the last plain ICP iterates that best cancels their residuals, kept only when its truncated
    /// energy (mean of min(d², gate²) over the source) does not rise, else the plain step is taken (one more
    /// pass); a stop test that fires right after an extrapolated step is confirmed by a plain one. Point-to-point
    /// ICP creeps to its minimum in many small aligned steps, which this cuts (the bench's 20k crop: 33 -> 20-25
    /// iterations) and ends nearer the minimum; point-to-plane needs few steps and gains nothing. 3 works well.
    #[serde(default)]
    pub anderson_history: usize,
    /// Restrict the rotation to this axis of the source frame (4 DoF: rotation about the axis + translation),
    /// e.g. gravity's up for an object known to rest upright on a level support. A unit vector; `None` (the
    /// default) solves all 6 DoF. The axis keeps its direction in the target frame while the pose changes only
    /// by rotations about it, so a start whose axis matches the target's stays matched.
    #[serde(default)]
    pub rotation_axis_source: Option<Vector3<f64>>,
}

impl Default for IcpParams {
    /// Point-to-plane, 2 cm gate, 30 iterations, stop on changes below 1e-6 (fraction) and 1 µm (RMSE), 1 µm / 1 µrad steps, no trimming, Huber at
    /// 5 mm, exact nearest neighbours.
    fn default() -> Self {
        Self {
            method: IcpMethod::PointToPlane,
            max_correspondence_m: 0.02,
            max_iterations: 30,
            min_fraction_change: 1e-6,
            min_rmse_change_m: 1e-6,
            min_step_m: 1e-6,
            min_step_rad: 1e-6,
            trim_fraction: 0.0,
            robust: RobustKernel::Huber { k_m: 0.005 },
            approximate_nearest: false,
            approximate_until_step_m: 0.0,
            projective_coarse: false,
            coarse_max_points: 0,
            anderson_history: 0,
            rotation_axis_source: None,
        }
    }
}

impl IcpParams {
    /// Same parameters with another correspondence gate.
    pub fn with_max_correspondence(mut self, m: f64) -> Self {
        self.max_correspondence_m = m;
        self
    }

    /// Same parameters with the rotation restricted to `axis` of the source frame (see
    /// [`IcpParams::rotation_axis_source`]), or unrestricted for `None`.
    pub fn with_rotation_axis(mut self, axis: Option<Vector3<f64>>) -> Self {
        self.rotation_axis_source = axis;
        self
    }
}

/// Result of an ICP run. All metrics are evaluated at the returned pose, over the source points.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IcpResult {
    /// Pose of the source frame in the target frame: `p_target = t_target_source * p_source`.
    pub t_target_source: Isometry3<f64>,
    /// Fraction of source points whose nearest target point lies within `max_correspondence_m` (0..1).
    pub inlier_fraction: f64,
    /// Number of such source points.
    pub inliers: usize,
    /// RMS of the point-to-point distances of those inliers, metres.
    pub inlier_rmse_m: f64,
    /// Iterations run (pose updates made).
    pub iterations: usize,
    /// True when a stopping test fired before `max_iterations`.
    pub converged: bool,
}
