//! Errors of the calibration pipeline: bad images, missing targets, bad calibration files, failed fits.

use std::path::PathBuf;

/// Everything that can go wrong while detecting, fitting, reading or writing a calibration.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// The target specification is invalid (square counts, sizes, dictionary).
    #[error("invalid calibration target: {0}")]
    InvalidTarget(String),
    /// An image file could not be read or decoded.
    #[error("cannot read image {path}: {reason}")]
    Image {
        /// The file.
        path: PathBuf,
        /// What the decoder said.
        reason: String,
    },
    /// The image holds no detectable calibration target (or too few of its corners).
    #[error("no calibration target in {what}: {reason}")]
    NoTarget {
        /// Which image (file name or view label).
        what: String,
        /// Why (the detector's miss, or the corner count).
        reason: String,
    },
    /// Too little data to fit (too few usable views or corners for a camera).
    #[error("not enough data to calibrate: {0}")]
    NotEnoughData(String),
    /// The optimiser failed (non-finite residuals, no progress).
    #[error("calibration fit failed: {0}")]
    FitFailed(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A calibration TOML file is malformed or misses a field (the message names the field and line).
    #[error("calibration file {path}: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// The parser's message, naming the field.
        message: String,
    },
    /// A calibration file parsed but holds an impossible value (named).
    #[error("calibration file {path}: field `{field}`: {message}")]
    BadValue {
        /// The file.
        path: PathBuf,
        /// Dotted field name, e.g. `ir.intrinsics.fx`.
        field: String,
        /// What is wrong.
        message: String,
    },
}
