//! Joint trajectories: the data type, JSON/CSV files, splines through joint waypoints, time parametrisation
//! within velocity/acceleration/jerk limits, and straight-line tool paths.

mod cartesian;
pub mod io;
mod spline;
mod timing;
mod types;

pub use cartesian::{straight_line, LineSpacing};
pub use spline::JointSpline;
pub use timing::{
    min_duration, time_parametrise, MotionLimits, DEFAULT_ACCELERATION_LIMIT, DEFAULT_JERK_LIMIT,
};
pub use types::{JointTrajectory, TrajectoryPoint};
