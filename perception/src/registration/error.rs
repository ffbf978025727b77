//! Registration errors.

use crate::candidates::CandidateError;
use crate::cloud::CloudError;
use crate::icp::IcpError;
use thiserror::Error;

/// What can go wrong estimating a pose.
#[derive(Debug, Error)]
pub enum RegistrationError {
    /// The crop has no points (the object is not in view, or the segmentation missed it).
    #[error("crop for {object:?} is empty")]
    EmptyCrop { object: String },
    /// The crop has too few points to register.
    #[error("crop for {object:?} has {points} points; at least {min} are needed")]
    TooFewPoints { object: String, points: usize, min: usize },
    /// The crop is malformed (non-finite points, mismatched arrays).
    #[error("crop for {object:?}: {source}")]
    BadCrop { object: String, source: CloudError },
    /// The object model could not be built (mesh without faces, NaN vertices, ..).
    #[error("model {object:?}: {source}")]
    Model { object: String, source: CandidateError },
    /// ICP failed.
    #[error("ICP for {object:?}: {source}")]
    Icp { object: String, source: IcpError },
    /// Every hypothesis failed to register.
    #[error("no candidate of {object:?} registered to the crop")]
    NoHypothesis { object: String },
    /// A parameter is out of range.
    #[error("invalid registration parameter {name} = {value}: {why}")]
    InvalidParameter { name: &'static str, value: f64, why: &'static str },
}
