//! The paper's published numbers (Wong et al., SegICP-DSR), shown in a column beside ours in every report.
//!
//! Experiment 1 is the LabelFusion benchmark (4493 frames); experiment 2 the oil-filler cap grasp (20 engine
//! poses); experiment 3 the funnel insertion (10 engine poses × 5 insertions per method).

/// Pose-estimation accuracy of one method in experiment 1: success rate and the error statistics over the
/// successful frames (success: < 50 mm and < 15°).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperAccuracy {
    /// Method name as in our reports.
    pub method: &'static str,
    /// Success rate, percent.
    pub success_percent: f64,
    /// Mean translation error over successes, mm.
    pub translation_mm_mean: f64,
    /// Its standard deviation, mm.
    pub translation_mm_std: f64,
    /// Mean rotation error over successes, degrees.
    pub rotation_deg_mean: f64,
    /// Its standard deviation, degrees.
    pub rotation_deg_std: f64,
}

/// Frames in the paper's experiment 1 (the LabelFusion benchmark).
pub const EXP1_FRAMES: usize = 4493;

/// Experiment 1, SegICP-DSR.
pub const EXP1_SEGICP_DSR: PaperAccuracy = PaperAccuracy {
    method: "SegICP-DSR",
    success_percent: 96.7,
    translation_mm_mean: 7.9,
    translation_mm_std: 7.6,
    rotation_deg_mean: 1.70,
    rotation_deg_std: 0.71,
};

/// Experiment 1, SegICP (single frame).
pub const EXP1_SEGICP: PaperAccuracy = PaperAccuracy {
    method: "SegICP",
    success_percent: 82.4,
    translation_mm_mean: 11.6,
    translation_mm_std: 14.8,
    rotation_deg_mean: 1.61,
    rotation_deg_std: 2.35,
};

/// The paper's experiment-1 row for a method name (`SegICP`, `SegICP-DSR`); none for other rows.
pub fn exp1_row(method: &str) -> Option<&'static PaperAccuracy> {
    [&EXP1_SEGICP, &EXP1_SEGICP_DSR].into_iter().find(|p| p.method == method)
}

/// Experiment 2: successful cap grasps with SegICP-DSR, of [`EXP2_TRIALS`] (SegICP was not tried).
pub const EXP2_SEGICP_DSR_GRASPS: usize = 17;
/// Experiment 2: engine poses tried.
pub const EXP2_TRIALS: usize = 20;

/// Experiment 3: successful funnel insertions with SegICP-DSR, of [`EXP3_TRIALS`].
pub const EXP3_SEGICP_DSR_INSERTIONS: usize = 48;
/// Experiment 3: successful funnel insertions with SegICP, of [`EXP3_TRIALS`].
pub const EXP3_SEGICP_INSERTIONS: usize = 27;
/// Experiment 3: insertions per method (10 engine poses × 5).
pub const EXP3_TRIALS: usize = 50;
/// Experiment 3: engine poses.
pub const EXP3_ENGINE_POSES: usize = 10;
/// Experiment 3: insertions per engine pose.
pub const EXP3_INSERTIONS_PER_POSE: usize = 5;

/// Experiment 3: standard deviation of the pose estimates per engine pose, SegICP-DSR (mm, degrees).
pub const EXP3_SEGICP_DSR_POSE_STD: (f64, f64) = (0.15, 0.03);
/// Experiment 3: standard deviation of the pose estimates per engine pose, SegICP (mm, degrees).
pub const EXP3_SEGICP_POSE_STD: (f64, f64) = (4.37, 1.42);

/// Where the numbers come from, for report footers.
pub const CITATION: &str = "Wong et al., SegICP-DSR: dense semantic scene reconstruction and registration \
    for closed-loop autonomous manipulation (Draper)";
