//! Trial scoring from the physics state: the cap grasp and the funnel insertion, their named failure modes,
//! and the serde [`TrialResult`] written as one JSON line per trial.
//!
//! A [`TrialMonitor`] watches the world at every step (peak contact forces by kind, the task object's
//! highest lift, whether the tip ever went below the rim); the final verdict combines that history with the
//! final state. No tolerance is checked against the planner's numbers: a grasp succeeds when the cap is up
//! and between the pads, an insertion when the tip is physically inside the port.

pub mod backend;
pub mod cap_grasp;
pub mod funnel_insertion;
pub mod monitor;
pub mod trial;

pub use backend::ScoredWorld;
pub use cap_grasp::{score_cap_grasp, CapGraspFailure, CapGraspScore};
pub use funnel_insertion::{score_funnel_insertion, FunnelFailure, FunnelScore};
pub use monitor::TrialMonitor;
pub use trial::{NamedPose, TaskKind, TrialInputs, TrialOutcome, TrialResult};
