//! Task planners: the cap grasp and the funnel insertion, producing timed arm trajectories with gripper
//! events, plus the executor interface that a physics simulation implements.

mod execute;
mod grasp;
mod insertion;
mod plan;

pub use execute::{ExecutionOutcome, KinematicExecutor, PlanExecutor};
pub use grasp::{plan_cap_grasp, tcp_grasp_pose, CapGraspParams, CapGraspPlan};
pub use insertion::{
    default_t_tcp_funnel, plan_funnel_insertion, t_tcp_funnel, tip_pose, InsertionParams, InsertionPlan,
};
pub use plan::{GripperCommand, GripperEvent, PlanSegment, PlannerSettings, SegmentKind, TaskPlan};

#[cfg(test)]
mod tests;
