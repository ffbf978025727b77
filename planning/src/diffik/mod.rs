//! Differential inverse kinematics as a QP solved by clarabel (Drake's `DoDifferentialInverseKinematics`
//! formulation plus collision velocity dampers), with a fixed QP structure reused across steps.

mod params;
mod qp;
mod rows;
mod solver;

pub use params::{DamperParams, DiffIkParams, TaskMode};
pub use rows::DistanceRows;
pub use solver::{DiffIk, DiffIkOutcome, DiffIkStatus};

#[cfg(test)]
mod tests;
