//! The entry point for executing plans: a physics simulation (or a real robot driver) implements
//! [`PlanExecutor`]; [`KinematicExecutor`] replays a plan exactly, for kinematic checks.

use nalgebra::Isometry3;

use super::plan::{GripperCommand, TaskPlan};
use crate::arm::Arm;
use crate::error::PlanningError;

/// What came out of executing a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct ExecutionOutcome {
    /// Final arm configuration reached (rad).
    pub q_final: Vec<f64>,
    /// Final `T_world_tcp`.
    pub t_world_tcp_final: Isometry3<f64>,
    /// Final gripper opening (m).
    pub gripper_width_m: f64,
    /// Largest joint tracking error seen (rad); 0 for exact replay.
    pub max_tracking_error_rad: f64,
}

/// Something that can run a plan: tracks `plan.trajectory` and fires `plan.gripper_events` at their times.
/// The physics engine's controller implements this; task success (cap lifted, tip in the port) is judged
/// by the caller from the executor's world state.
pub trait PlanExecutor {
    /// Executes the plan from its first point.
    ///
    /// # Errors
    /// Whatever the executor cannot do (e.g. the start configuration differs from the robot's state).
    fn execute(&mut self, plan: &TaskPlan) -> Result<ExecutionOutcome, PlanningError>;
}

/// Exact kinematic replay: the arm is wherever the trajectory says, the gripper at its last command.
pub struct KinematicExecutor<'a> {
    /// The arm model.
    pub arm: &'a Arm,
}

impl PlanExecutor for KinematicExecutor<'_> {
    fn execute(&mut self, plan: &TaskPlan) -> Result<ExecutionOutcome, PlanningError> {
        let q = plan.trajectory.last_positions().ok_or_else(|| PlanningError::PlanFailed {
            plan: plan.name.clone(),
            reason: "empty trajectory".into(),
        })?;
        let width = plan
            .gripper_events
            .last()
            .map(|e| match e.command {
                GripperCommand::Open | GripperCommand::Close => e.width_m,
            })
            .unwrap_or(robots::models::GRIPPER_MAX_OPENING_M);
        Ok(ExecutionOutcome {
            q_final: q.to_vec(),
            t_world_tcp_final: self.arm.world_tcp(q),
            gripper_width_m: width,
            max_tracking_error_rad: 0.0,
        })
    }
}
