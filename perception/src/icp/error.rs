//! ICP errors.

use thiserror::Error;

/// What can go wrong in an ICP call.
#[derive(Debug, Error)]
pub enum IcpError {
    /// The source cloud is empty.
    #[error("ICP source cloud is empty")]
    EmptySource,
    /// The target cloud is empty.
    #[error("ICP target cloud is empty")]
    EmptyTarget,
    /// Point-to-plane needs target normals.
    #[error("point-to-plane ICP needs target normals, and the target has none")]
    MissingNormals,
    /// A coordinate is NaN or infinite.
    #[error("{which} point {index} is not finite")]
    NonFinite { which: &'static str, index: usize },
    /// A parameter is out of range.
    #[error("invalid ICP parameter {name} = {value}: {why}")]
    InvalidParameter { name: &'static str, value: f64, why: &'static str },
    /// Normals do not match the points.
    #[error("target has {points} points but {normals} normals")]
    NormalCount { points: usize, normals: usize },
}
