//! Errors of the dense fusion stage.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong feeding frames to the fusion pipeline or reading and writing its files.
#[derive(Debug, Error)]
pub enum FusionError {
    /// An image does not have the size of its camera.
    #[error("{what} image is {got_w}x{got_h} but its camera is {want_w}x{want_h}")]
    SizeMismatch {
        /// Which image (depth, labels, rgb).
        what: &'static str,
        /// Width found, pixels.
        got_w: u32,
        /// Height found, pixels.
        got_h: u32,
        /// Width expected, pixels.
        want_w: u32,
        /// Height expected, pixels.
        want_h: u32,
    },
    /// A frame with zero pixels.
    #[error("empty frame: the depth image has no pixels")]
    EmptyFrame,
    /// Every depth pixel is invalid (0, 65535 or out of range), so there is nothing to track or fuse.
    #[error("frame {index}: no valid depth pixel (all 0, saturated or outside {min_m}..{max_m} m)")]
    NoValidDepth {
        /// Frame number.
        index: u64,
        /// Closest accepted depth, metres.
        min_m: f32,
        /// Farthest accepted depth, metres.
        max_m: f32,
    },
    /// A parameter is outside its valid range.
    #[error("invalid fusion parameter {name} = {value}: {why}")]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// Its value, printed.
        value: String,
        /// The valid range or rule.
        why: &'static str,
    },
    /// A file could not be read or written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        error: std::io::Error,
    },
    /// A file's contents are malformed.
    #[error("{}: line {line}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 when not line-based).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// An image file could not be decoded or has the wrong pixel format.
    #[error("{}: {message}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A sequence directory holds no frames.
    #[error("{}: no frames found ({what})", path.display())]
    NoFrames {
        /// The directory.
        path: PathBuf,
        /// What was looked for.
        what: String,
    },
    /// The simulator's frame directory could not be read.
    #[error(transparent)]
    FrameDir(#[from] robots::sensor::FrameDirError),
}

impl FusionError {
    /// An [`FusionError::Io`] for `path`.
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> FusionError {
        let path = path.into();
        move |error| FusionError::Io { path, error }
    }
}
