//! Errors of the planning crate.

use thiserror::Error;

/// Everything that can go wrong while building planning models, planning, or reading trajectories.
#[derive(Debug, Error)]
pub enum PlanningError {
    /// A link named by the caller does not exist in the kinematic tree.
    #[error("robot '{model}': no link named '{link}'")]
    UnknownLink {
        /// Robot model name.
        model: String,
        /// The missing link.
        link: String,
    },
    /// The tip link is not below the base link in the tree.
    #[error("robot '{model}': link '{tip}' is not a descendant of '{base}'")]
    NotAChain {
        /// Robot model name.
        model: String,
        /// Chain base link.
        base: String,
        /// Chain tip link.
        tip: String,
    },
    /// A joint on the chain is a mimic joint, which a serial chain cannot represent.
    #[error("robot '{model}': joint '{joint}' on the chain is a mimic joint (unsupported)")]
    MimicInChain {
        /// Robot model name.
        model: String,
        /// The joint.
        joint: String,
    },
    /// A configuration or vector has the wrong length.
    #[error("{what}: expected {expected} entries, got {got}")]
    Dimension {
        /// Which quantity.
        what: String,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// The QP solver could not be set up (bad dimensions or settings).
    #[error("QP setup failed: {0}")]
    QpSetup(String),
    /// A collision shape could not be built.
    #[error("collision shape for '{name}': {reason}")]
    Shape {
        /// Link or object name.
        name: String,
        /// What went wrong.
        reason: String,
    },
    /// Inverse kinematics found no solution for a waypoint.
    #[error("IK failed for {what}: best position error {pos_err_m:.6} m, angle {angle_err_rad:.6} rad")]
    IkFailed {
        /// Which target.
        what: String,
        /// Best position error reached (m).
        pos_err_m: f64,
        /// Best angle error reached (rad).
        angle_err_rad: f64,
    },
    /// A planned path is not usable (e.g. collision, joint jump between waypoints).
    #[error("plan '{plan}': {reason}")]
    PlanFailed {
        /// The plan or segment name.
        plan: String,
        /// Why.
        reason: String,
    },
    /// A trajectory file could not be read or written.
    #[error("{path}: {error}")]
    Io {
        /// File path.
        path: String,
        /// The OS error.
        #[source]
        error: std::io::Error,
    },
    /// A trajectory file is malformed; `location` names the line/field.
    #[error("{source_name}: {location}: {message}")]
    Format {
        /// File path or source name.
        source_name: String,
        /// Where: "line 3, column 'iiwa_joint_2'", "points[4].positions[2]", ...
        location: String,
        /// What is wrong.
        message: String,
    },
    /// A robot-model error from the robots crate (its message).
    #[error("robot model: {0}")]
    Robot(String),
    /// Plot output failed.
    #[error("plot '{path}': {message}")]
    Plot {
        /// Output path.
        path: String,
        /// The backend's message.
        message: String,
    },
}
