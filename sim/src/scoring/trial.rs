//! The record of one trial, written as one JSON line.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

/// Which task a trial ran.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskKind {
    /// Grasp the oil-filler cap and lift it out of the port.
    CapGrasp,
    /// Insert the held funnel's tip into the fill port.
    FunnelInsertion,
}

/// A pose the planner used, with where it came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NamedPose {
    /// What the pose is (e.g. "T_world_port").
    pub name: String,
    /// The pose (world frame).
    pub pose: Isometry3<f64>,
    /// Its source: "ground_truth", "segicp", "segicp_dsr", "perturbed(+6mm y)", ...
    pub source: String,
}

/// Everything that went into a trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialInputs {
    /// Scene name.
    pub scene: String,
    /// Scene seed.
    pub seed: u64,
    /// The poses the planner used.
    pub poses: Vec<NamedPose>,
    /// Physics engine ("rapier3d-f64 0.36" or "mujoco 3.17").
    pub engine: String,
    /// Gripper squeeze force per pad (N).
    pub grip_force_n: f64,
    /// Step (s).
    pub dt_s: f64,
}

/// Outcome.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrialOutcome {
    /// The task succeeded.
    Success,
    /// It failed (see the failure mode).
    Failure,
}

/// The result of one trial (one JSON line).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    /// Task.
    pub task: TaskKind,
    /// Inputs.
    pub inputs: TrialInputs,
    /// Success or failure.
    pub outcome: TrialOutcome,
    /// Failure mode in snake case ("missed", "grasped_port_assembly", "rim_collision", ...), if failed.
    pub failure_mode: Option<String>,
    /// Largest contact force on the robot or the task object, grip contacts excluded (N).
    pub peak_contact_force_n: f64,
    /// Engine translation over the trial (m).
    pub engine_displacement_m: f64,
    /// Engine rotation over the trial (rad).
    pub engine_rotation_rad: f64,
    /// Task-specific numbers (lift, tip depth, ...), as a JSON object.
    pub details: serde_json::Value,
    /// Simulated time (s).
    pub sim_time_s: f64,
    /// Wall-clock time of the simulation (s).
    pub wall_time_s: f64,
}

impl TrialResult {
    /// One JSON line (no trailing newline).
    pub fn to_json_line(&self) -> String {
        // Serialising plain data with finite numbers cannot fail; non-finite numbers become null.
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }
}

/// Snake-case name of a serde enum value (for failure modes).
pub fn mode_name<T: Serialize>(mode: &T) -> String {
    let s = serde_json::to_string(mode).unwrap_or_default();
    let s = s.trim_matches('"');
    let mut out = String::new();
    for (i, ch) in s.chars().enumerate() {
        if ch.is_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.extend(ch.to_lowercase());
        } else {
            out.push(ch);
        }
    }
    out
}
