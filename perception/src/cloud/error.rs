//! Errors of the point-cloud stage.

use thiserror::Error;

/// What can go wrong turning images into clouds or processing clouds.
#[derive(Debug, Error)]
pub enum CloudError {
    /// The depth image's size differs from the depth camera's.
    #[error("depth image is {got_w}x{got_h} but the depth camera model is {want_w}x{want_h}")]
    DepthSize { got_w: u32, got_h: u32, want_w: u32, want_h: u32 },
    /// The label image's size differs from the RGB camera's.
    #[error("label image is {got_w}x{got_h} but the RGB camera model is {want_w}x{want_h}")]
    LabelSize { got_w: u32, got_h: u32, want_w: u32, want_h: u32 },
    /// A depth value is NaN or infinite (float depth images).
    #[error("depth pixel (u {u}, v {v}) is not finite ({value}); mark invalid pixels with 0 instead")]
    NonFiniteDepth { u: u32, v: u32, value: f32 },
    /// A depth value is negative (float depth images).
    #[error("depth pixel (u {u}, v {v}) is negative ({value} m)")]
    NegativeDepth { u: u32, v: u32, value: f32 },
    /// A point has a NaN or infinite coordinate.
    #[error("point {index} has a non-finite coordinate")]
    NonFinitePoint { index: usize },
    /// A normal has a NaN or infinite component.
    #[error("normal {index} has a non-finite component")]
    NonFiniteNormal { index: usize },
    /// A per-point array does not have one entry per point.
    #[error("cloud has {points} points but {len} {what}")]
    LengthMismatch { what: &'static str, len: usize, points: usize },
    /// A parameter is out of its valid range.
    #[error("invalid parameter {name} = {value}: {why}")]
    InvalidParameter { name: &'static str, value: f64, why: &'static str },
    /// Writing a file failed.
    #[error("writing {path}: {source}")]
    Io { path: String, source: std::io::Error },
}
