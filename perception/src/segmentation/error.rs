//! Segmentation errors.

use std::path::PathBuf;

use super::onnx::OnnxError;

/// Why segmentation failed.
#[derive(Debug, thiserror::Error)]
pub enum SegmentationError {
    /// The model file does not exist or cannot be read.
    #[error("{path}: cannot read the segmentation model: {message} (expected an ONNX model with input `image` float32 {expected_input:?} and output `logits` float32 [1, {classes}, H, W])")]
    ModelMissing {
        /// The file.
        path: PathBuf,
        /// Cause.
        message: String,
        /// The input shape expected.
        expected_input: [usize; 4],
        /// Number of classes expected.
        classes: usize,
    },
    /// The file is not a usable ONNX model.
    #[error("{path}: not a usable segmentation model: {message} (expected an ONNX model with input `image` float32 {expected_input:?} and output `logits` float32 [1, {classes}, H, W])")]
    ModelCorrupt {
        /// The file.
        path: PathBuf,
        /// Cause.
        message: String,
        /// The input shape expected.
        expected_input: [usize; 4],
        /// Number of classes expected.
        classes: usize,
    },
    /// The model's inputs, outputs or metadata do not match the segmentation contract.
    #[error("{path}: wrong model shape: {message} (expected input `image` float32 {expected_input:?}, output `logits` float32 {expected_output:?})")]
    ModelShape {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
        /// Input shape expected.
        expected_input: Vec<usize>,
        /// Output shape expected.
        expected_output: Vec<usize>,
    },
    /// A frame the model cannot take.
    #[error("image of {width}x{height} cannot be fed to a {in_w}x{in_h} model: the size must be the model size times an integer")]
    ImageSize {
        /// Frame width.
        width: u32,
        /// Frame height.
        height: u32,
        /// Model input width.
        in_w: u32,
        /// Model input height.
        in_h: u32,
    },
    /// The inference engine failed.
    #[error("{path}: inference failed: {message}")]
    Inference {
        /// Model file.
        path: PathBuf,
        /// Cause.
        message: String,
    },
    /// The oracle was asked without ground truth.
    #[error("the oracle segmenter needs the frame's ground truth (simulation only), and none was given")]
    NoTruth,
    /// Interpreter error outside a model load (e.g. from a test graph).
    #[error(transparent)]
    Onnx(#[from] OnnxError),
}
