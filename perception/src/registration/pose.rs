//! Pose estimates and their diagnostics.

use crate::candidates::ViewDirection;
use nalgebra::Isometry3;
use scenes::ObjectClass;
use serde::{Deserialize, Serialize};

/// Where a pose came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum PoseSource {
    /// Taken from simulation truth (an oracle), not estimated.
    Oracle,
    /// Estimated from sensor data.
    Estimated,
}

/// Model-to-scene and scene-to-model agreement of a registered model, at the selection gate τ.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SelectionMetric {
    /// Gate τ, metres.
    pub tau_m: f64,
    /// Fraction of the model points visible from the viewpoint (rendered at the estimate) that have a crop point
    /// within τ. Occlusion by clutter lowers it for every hypothesis alike.
    pub model_inlier_fraction: f64,
    /// RMS distance of those model inliers to their nearest crop point, metres.
    pub model_inlier_rmse_m: f64,
    /// Fraction of crop points (after down-sampling) with a visible model point within τ.
    pub scene_inlier_fraction: f64,
    /// The score hypotheses are ranked by: `model_inlier_fraction * scene_inlier_fraction`.
    pub score: f64,
}

/// Milliseconds spent in each stage of one estimate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimings {
    /// Validation, outlier removal, down-sampling, the crop's kd-tree.
    pub preprocess_ms: f64,
    /// Initial poses and pruning.
    pub init_ms: f64,
    /// Coarse ICP over all kept candidates.
    pub coarse_ms: f64,
    /// Renders at the hypotheses, fine ICP and the selection metric (wall time; hypotheses run in parallel).
    pub refine_ms: f64,
    /// Of `refine_ms`: model renders at the hypotheses' poses, summed over hypotheses (CPU time).
    pub render_ms: f64,
    /// Of `refine_ms`: fine ICP (kd-trees of the renders included), summed over hypotheses (CPU time).
    pub fine_icp_ms: f64,
    /// Of `refine_ms`: the selection metric (model-to-scene and scene-to-model inliers), summed over hypotheses
    /// (CPU time).
    pub selection_ms: f64,
    /// Whole call.
    pub total_ms: f64,
}

/// What the estimator did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EstimateDiagnostics {
    /// Crop points given.
    pub crop_points: usize,
    /// Crop points after outlier removal.
    pub crop_points_kept: usize,
    /// Points in the coarse and fine source clouds.
    pub coarse_points: usize,
    /// Points in the fine source cloud.
    pub fine_points: usize,
    /// Candidates in the object's set.
    pub candidates_total: usize,
    /// Candidates skipped by pruning around the previous estimate.
    pub candidates_pruned: usize,
    /// Candidates registered in the coarse stage.
    pub candidates_tried: usize,
    /// Hypotheses refined (rendered at their pose, fine ICP, selection metric).
    pub hypotheses_refined: usize,
    /// True when pruning fell back to the full set (previous estimate too far from the crop).
    pub prune_fallback: bool,
    /// True when the previous estimate, refined alone, scored well enough to be accepted without registering
    /// any candidate (the warm-start early exit, [`crate::registration::PruneParams::accept_score`]).
    pub warm_accepted: bool,
    /// Index of the candidate that won, `None` when the previous estimate's seed won.
    pub chosen_candidate: Option<usize>,
    /// View of the winning candidate.
    pub chosen_view: Option<ViewDirection>,
    /// Iterations of the winner's coarse and fine ICP together.
    pub icp_iterations: usize,
    /// Fine ICP inlier fraction (crop points with a model point within the last fine gate).
    pub icp_inlier_fraction: f64,
    /// Fine ICP inlier RMSE, metres.
    pub icp_inlier_rmse_m: f64,
    /// Score of the runner-up hypothesis (0 when only one), to judge ambiguity.
    pub runner_up_score: f64,
    /// Stage timings.
    pub timings: StageTimings,
}

/// The pose of one object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseEstimate {
    /// Object name.
    pub object: String,
    /// Object class.
    pub class: ObjectClass,
    /// Pose of the object in the frame of the cloud it was estimated from: `p_cloud = t_cloud_object * p_object`.
    /// For single-frame clouds from `DepthProjector` the cloud frame is the RGB camera's optical frame
    /// (`kinect_rgb_optical`), so this is `T_rgb_object`; for a fused world-frame cloud it is `T_world_object`.
    pub t_cloud_object: Isometry3<f64>,
    /// Oracle or estimated.
    pub source: PoseSource,
    /// Agreement of the chosen hypothesis with the crop.
    pub metric: SelectionMetric,
    /// What the estimator did (empty for oracle poses).
    pub diagnostics: EstimateDiagnostics,
}

impl PoseEstimate {
    /// An oracle pose (simulation truth) in some cloud frame, marked as such.
    pub fn oracle(object: &str, class: ObjectClass, t_cloud_object: Isometry3<f64>) -> Self {
        Self {
            object: object.to_string(),
            class,
            t_cloud_object,
            source: PoseSource::Oracle,
            metric: SelectionMetric::default(),
            diagnostics: EstimateDiagnostics::default(),
        }
    }

    /// The pose in another frame: `t_other_object = t_other_cloud * t_cloud_object`.
    pub fn in_frame(&self, t_other_cloud: &Isometry3<f64>) -> Isometry3<f64> {
        t_other_cloud * self.t_cloud_object
    }
}
