//! Trajectory validation before a plan goes to a robot: joint names, timing, position/velocity/
//! acceleration/jerk limits, self and environment collisions with a margin, distance to singularity and the
//! torque needed against gravity; every violation reported with time, subject and amount; an SVG plot.

mod plot;
mod validator;
mod violation;

pub use plot::{write_svg, PlotLimits};
pub use validator::{ValidationConfig, Validator};
pub use violation::{ValidationReport, ValidationSummary, Violation, ViolationKind};

#[cfg(test)]
mod tests;
