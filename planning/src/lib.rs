//! Planning: differential IK as a QP, trajectories, grasp and insertion planners, trajectory validation.
#![warn(missing_docs)]
// Numeric kernels index several parallel arrays with one loop counter; iterator chains would obscure them.
#![allow(clippy::needless_range_loop)]

pub mod arm;
pub mod bench;
pub mod collision;
pub mod diffik;
pub mod error;
pub mod ik;
pub mod kinematics;
pub mod tasks;
pub mod trajectory;
pub mod validate;

pub use error::PlanningError;
