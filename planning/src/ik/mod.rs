//! Full pose inverse kinematics: damped least squares (Levenberg–Marquardt) with joint limits and seeded
//! random restarts.

mod cholesky;
mod lm;

pub use lm::{pose_error, IkParams, IkSolution, IkSolver};

#[cfg(test)]
mod tests;
