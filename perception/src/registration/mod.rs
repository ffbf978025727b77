//! SegICP registration: an object's pose from a labelled crop, its CAD model's ray-cast candidates, ICP and
//! model-to-scene selection, with optional pruning around the previous estimate.

pub mod bench;
mod error;
mod model;
mod pose;
mod pose_error;
mod segicp;

pub use error::RegistrationError;
pub use model::{ObjectModel, Symmetry};
pub use pose::{EstimateDiagnostics, PoseEstimate, PoseSource, SelectionMetric, StageTimings};
pub use pose_error::{pose_error, PoseError, SUCCESS_ROTATION_DEG, SUCCESS_TRANSLATION_MM};
pub(crate) use segicp::stride_cap;
pub use segicp::{initial_pose, PruneParams, SegIcp, SegIcpParams};
