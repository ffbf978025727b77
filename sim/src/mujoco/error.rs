//! Errors of building a MuJoCo world.

use thiserror::Error;

use crate::physics::PhysicsError;

/// What can go wrong building a MuJoCo world from a [`crate::physics::WorldSpec`].
#[derive(Debug, Error)]
pub enum MujocoError {
    /// The spec itself is at fault (names the body, joint or object).
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// MuJoCo's compiler rejected the generated MJCF (its message), or the compiled model lacks an element.
    #[error("mujoco: {0}")]
    Compile(String),
}
