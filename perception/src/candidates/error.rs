//! Errors of candidate generation.

use thiserror::Error;

/// What can go wrong preparing a mesh or rendering candidates.
#[derive(Debug, Error)]
pub enum CandidateError {
    /// The mesh has no triangles.
    #[error("mesh {name:?} has no triangles")]
    NoFaces { name: String },
    /// A triangle refers to a vertex that does not exist.
    #[error(
        "mesh {name:?}: triangle {triangle} refers to vertex {vertex}, but there are {vertices} vertices"
    )]
    BadIndex { name: String, triangle: usize, vertex: u32, vertices: usize },
    /// A vertex has a NaN or infinite coordinate.
    #[error("mesh {name:?}: vertex {vertex} is not finite")]
    NonFiniteVertex { name: String, vertex: usize },
    /// Every triangle has zero area.
    #[error("mesh {name:?} has no triangle with non-zero area")]
    Degenerate { name: String },
    /// A parameter is out of range.
    #[error("invalid candidate parameter {name} = {value}: {why}")]
    InvalidParameter { name: &'static str, value: f64, why: &'static str },
    /// A view saw nothing of the object.
    #[error("mesh {name:?}: view at azimuth {azimuth_deg:.1} deg, elevation {elevation_deg:.1} deg sees no surface")]
    EmptyView { name: String, azimuth_deg: f64, elevation_deg: f64 },
}
