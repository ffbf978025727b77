//! Errors of building and running a physics world.

use thiserror::Error;

/// Everything that can go wrong when a physics world is built from robot and scene descriptions or driven by a
/// plan. Each variant names the element (link, joint, object, trajectory point) that is at fault.
#[derive(Debug, Error)]
pub enum PhysicsError {
    /// A robot description cannot be turned into a multibody.
    #[error("robot '{robot}': {message}")]
    Robot {
        /// Robot (model) name.
        robot: String,
        /// What is wrong, naming the link or joint.
        message: String,
    },
    /// An object description cannot be turned into a rigid body.
    #[error("object '{object}': {message}")]
    Object {
        /// Object name.
        object: String,
        /// What is wrong (mass, friction, geometry...).
        message: String,
    },
    /// A trajectory or gripper command is malformed.
    #[error("plan: {message}")]
    Plan {
        /// What is wrong, naming the point or joint.
        message: String,
    },
    /// A name (joint, object, link) that the world does not know.
    #[error("unknown {kind} '{name}'")]
    Unknown {
        /// "joint", "object", "link"...
        kind: &'static str,
        /// The name asked for.
        name: String,
    },
    /// A snapshot could not be serialised or read back.
    #[error("snapshot: {0}")]
    Snapshot(String),
}
