//! Errors of the frame directory format.

use std::path::PathBuf;

use thiserror::Error;

/// Reading or writing a frame directory failed; every variant names the file.
#[derive(Debug, Error)]
pub enum FrameDirError {
    /// A file or directory could not be created, read or written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        error: std::io::Error,
    },
    /// A PNG could not be encoded or decoded.
    #[error("{}: {message}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// The codec's message.
        message: String,
    },
    /// A PNG has the wrong pixel format or size.
    #[error("{}: expected {expected}, found {found}", path.display())]
    WrongImage {
        /// The file.
        path: PathBuf,
        /// What the format requires.
        expected: String,
        /// What the file holds.
        found: String,
    },
    /// A line of `frames.jsonl` is not a valid record.
    #[error("{}: line {line}: {message}", path.display())]
    BadRecord {
        /// The `frames.jsonl` file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong (JSON error or the bad field).
        message: String,
    },
    /// A frame index past the end.
    #[error("{}: frame {index} requested but the directory holds {len}", dir.display())]
    OutOfRange {
        /// The directory.
        dir: PathBuf,
        /// Requested position.
        index: usize,
        /// Number of frames.
        len: usize,
    },
    /// The frame and truth given to the writer do not fit together (image sizes vs the rig's cameras).
    #[error("{}: frame {index}: {message}", dir.display())]
    Inconsistent {
        /// The directory.
        dir: PathBuf,
        /// Frame number.
        index: u64,
        /// What does not fit.
        message: String,
    },
}
