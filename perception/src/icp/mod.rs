//! Iterative closest point: point-to-point (weighted Kabsch) and point-to-plane (6x6 Gauss-Newton), kd-tree
//! correspondences with a distance gate, trimming and robust weights, multi-stage schedules.

mod error;
pub(crate) mod kdtree;
mod params;
mod projective;
mod solve;
mod target;

pub use error::IcpError;
pub use params::{IcpMethod, IcpParams, IcpResult, RobustKernel};
pub use projective::ProjectiveView;
pub use solve::{evaluate, icp, icp_schedule, Evaluation};
pub use target::IcpTarget;
