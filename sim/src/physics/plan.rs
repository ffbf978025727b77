//! What the controller consumes: a time-stamped joint trajectory for the arm plus gripper open/close events.
//!
//! Planning converts its own output into a [`ControlPlan`]; the physics world samples it at every control tick.

use serde::{Deserialize, Serialize};

use super::error::PhysicsError;

/// One knot of a joint trajectory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointKnot {
    /// Time from the start of the plan (s).
    pub time_s: f64,
    /// Joint positions (rad), in the order of [`JointPath::joint_names`].
    pub positions: Vec<f64>,
    /// Joint velocities (rad/s), same order.
    pub velocities: Vec<f64>,
}

/// A joint-space path through knots, interpolated by cubic Hermite splines (continuous position and velocity).
/// Before the first knot it holds the first; after the last it holds the last (zero velocity).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointPath {
    /// Names of the joints, one per position entry.
    pub joint_names: Vec<String>,
    /// Knots, strictly increasing in time.
    pub knots: Vec<JointKnot>,
}

/// A gripper command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum GripperAction {
    /// Open fully.
    Open,
    /// Close until the fingers stall on an object (force-limited) or reach the closed stop.
    Close,
}

/// A gripper command at a time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GripperEvent {
    /// Time from the start of the plan (s).
    pub time_s: f64,
    /// What to do.
    pub action: GripperAction,
}

/// Arm trajectory plus gripper events: the whole input of one physics trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControlPlan {
    /// The arm's joint path.
    pub arm: JointPath,
    /// Gripper commands, in time order.
    pub gripper: Vec<GripperEvent>,
}

impl JointPath {
    /// A path that holds `positions` forever.
    pub fn hold(joint_names: Vec<String>, positions: Vec<f64>) -> Self {
        let n = positions.len();
        Self { joint_names, knots: vec![JointKnot { time_s: 0.0, positions, velocities: vec![0.0; n] }] }
    }

    /// Checks sizes, finiteness and time order.
    pub fn validate(&self) -> Result<(), PhysicsError> {
        let n = self.joint_names.len();
        if self.knots.is_empty() {
            return Err(PhysicsError::Plan { message: "joint path has no knots".into() });
        }
        for (i, k) in self.knots.iter().enumerate() {
            if k.positions.len() != n || k.velocities.len() != n {
                return Err(PhysicsError::Plan {
                    message: format!(
                        "knot {i}: {} positions / {} velocities for {n} joints",
                        k.positions.len(),
                        k.velocities.len()
                    ),
                });
            }
            if !k.time_s.is_finite() || k.positions.iter().chain(&k.velocities).any(|v| !v.is_finite()) {
                return Err(PhysicsError::Plan { message: format!("knot {i}: non-finite value") });
            }
            if i > 0 && k.time_s <= self.knots[i - 1].time_s {
                return Err(PhysicsError::Plan { message: format!("knot {i}: time not increasing") });
            }
        }
        Ok(())
    }

    /// Time of the last knot (s).
    pub fn end_time(&self) -> f64 {
        self.knots.last().map_or(0.0, |k| k.time_s)
    }

    /// Position and velocity at time `t` (s), written into `q` and `qd` (resized to the joint count).
    pub fn sample(&self, t: f64, q: &mut Vec<f64>, qd: &mut Vec<f64>) {
        let n = self.joint_names.len();
        q.resize(n, 0.0);
        qd.resize(n, 0.0);
        let first = &self.knots[0];
        let last = self.knots.last().unwrap_or(first);
        if t <= first.time_s || self.knots.len() == 1 {
            let k = if t <= first.time_s { first } else { last };
            q.copy_from_slice(&k.positions);
            qd.iter_mut().for_each(|v| *v = 0.0);
            return;
        }
        if t >= last.time_s {
            q.copy_from_slice(&last.positions);
            qd.iter_mut().for_each(|v| *v = 0.0);
            return;
        }
        // Binary search for the segment [i, i+1] holding t.
        let i = self.knots.partition_point(|k| k.time_s <= t) - 1;
        let (a, b) = (&self.knots[i], &self.knots[i + 1]);
        let h = b.time_s - a.time_s;
        let s = (t - a.time_s) / h;
        let (s2, s3) = (s * s, s * s * s);
        let (h00, h10, h01, h11) =
            (2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, -2.0 * s3 + 3.0 * s2, s3 - s2);
        let (d00, d10, d01, d11) =
            (6.0 * s2 - 6.0 * s, 3.0 * s2 - 4.0 * s + 1.0, -6.0 * s2 + 6.0 * s, 3.0 * s2 - 2.0 * s);
        for j in 0..n {
            let (p0, p1, v0, v1) = (a.positions[j], b.positions[j], a.velocities[j], b.velocities[j]);
            q[j] = h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1;
            qd[j] = (d00 * p0 + d01 * p1) / h + d10 * v0 + d11 * v1;
        }
    }
}

impl ControlPlan {
    /// Validates the path and the order of gripper events.
    pub fn validate(&self) -> Result<(), PhysicsError> {
        self.arm.validate()?;
        for w in self.gripper.windows(2) {
            if w[1].time_s < w[0].time_s {
                return Err(PhysicsError::Plan { message: "gripper events not in time order".into() });
            }
        }
        Ok(())
    }

    /// The gripper command in force at time `t`: the last event at or before `t`, if any.
    pub fn gripper_at(&self, t: f64) -> Option<GripperAction> {
        self.gripper.iter().take_while(|e| e.time_s <= t).last().map(|e| e.action)
    }

    /// When the plan is over: its last knot or gripper event (s).
    pub fn end_time(&self) -> f64 {
        self.gripper.iter().map(|e| e.time_s).fold(self.arm.end_time(), f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path() -> JointPath {
        JointPath {
            joint_names: vec!["a".into()],
            knots: vec![
                JointKnot { time_s: 0.0, positions: vec![0.0], velocities: vec![0.0] },
                JointKnot { time_s: 1.0, positions: vec![1.0], velocities: vec![0.5] },
                JointKnot { time_s: 2.0, positions: vec![1.0], velocities: vec![0.0] },
            ],
        }
    }

    #[test]
    fn hermite_hits_knots_and_velocity_is_derivative() {
        let p = path();
        p.validate().unwrap();
        let (mut q, mut qd) = (Vec::new(), Vec::new());
        p.sample(1.0, &mut q, &mut qd);
        assert!((q[0] - 1.0).abs() < 1e-12 && (qd[0] - 0.5).abs() < 1e-12);
        let (mut q2, mut qd2) = (Vec::new(), Vec::new());
        let t = 0.37;
        p.sample(t, &mut q, &mut qd);
        p.sample(t + 1e-6, &mut q2, &mut qd2);
        assert!(((q2[0] - q[0]) / 1e-6 - qd[0]).abs() < 1e-4);
        p.sample(5.0, &mut q, &mut qd);
        assert_eq!((q[0], qd[0]), (1.0, 0.0));
    }

    #[test]
    fn bad_paths_are_rejected() {
        let mut p = path();
        p.knots[2].time_s = 1.0;
        assert!(p.validate().is_err());
        let mut p = path();
        p.knots[1].positions.push(0.0);
        assert!(p.validate().is_err());
    }
}
