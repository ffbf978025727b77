//! The time-stamped joint trajectory every planner produces and the validator and controllers consume.

use serde::{Deserialize, Serialize};

/// One sample of a [`JointTrajectory`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryPoint {
    /// Time from the trajectory start (s).
    pub time_s: f64,
    /// Joint positions (rad or m), in `joint_names` order.
    pub positions: Vec<f64>,
    /// Joint velocities (rad/s or m/s), if given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocities: Option<Vec<f64>>,
}

/// A time-stamped joint trajectory. JSON: `{"joint_names": [...], "points": [{"time_s": 0.0, "positions":
/// [...], "velocities": [...]}, ...]}` (velocities optional); CSV: see [`crate::trajectory::io`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    /// Joint names (URDF names), one per entry of each point.
    pub joint_names: Vec<String>,
    /// Samples, time strictly increasing.
    pub points: Vec<TrajectoryPoint>,
}

impl JointTrajectory {
    /// An empty trajectory for these joints.
    pub fn new(joint_names: Vec<String>) -> JointTrajectory {
        JointTrajectory { joint_names, points: Vec::new() }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.joint_names.len()
    }

    /// Time of the last point (s), 0 when empty.
    pub fn duration(&self) -> f64 {
        self.points.last().map(|p| p.time_s).unwrap_or(0.0)
    }

    /// Appends `other`'s points shifted to start at this trajectory's end (a first point at the same instant
    /// and configuration as the current last point is dropped).
    pub fn append(&mut self, other: &JointTrajectory) {
        let t0 = self.duration();
        for (i, p) in other.points.iter().enumerate() {
            if i == 0 && !self.points.is_empty() && p.time_s == 0.0 {
                continue;
            }
            let mut p = p.clone();
            p.time_s += t0;
            self.points.push(p);
        }
    }

    /// Positions at time `t` (s), linearly interpolated (clamped to the ends). `None` when empty.
    pub fn positions_at(&self, t: f64) -> Option<Vec<f64>> {
        let first = self.points.first()?;
        if t <= first.time_s {
            return Some(first.positions.clone());
        }
        let i = self.points.partition_point(|p| p.time_s <= t);
        if i >= self.points.len() {
            return self.points.last().map(|p| p.positions.clone());
        }
        let (a, b) = (&self.points[i - 1], &self.points[i]);
        let s = (t - a.time_s) / (b.time_s - a.time_s);
        Some(a.positions.iter().zip(&b.positions).map(|(x, y)| x + s * (y - x)).collect())
    }

    /// The final positions, if any.
    pub fn last_positions(&self) -> Option<&[f64]> {
        self.points.last().map(|p| p.positions.as_slice())
    }
}
