//! Semantic segmentation of Kinect RGB frames: class-id label images in the RGB camera.
//!
//! - [`Segmenter`]: the interface the rest of perception uses.
//! - [`CnnSegmenter`]: the trained SegNet-style network from an ONNX file (`models/segnet_a.onnx`), run by the
//!   pure-Rust [`onnx`] interpreter ([`PureRustBackend`], default) or, with the `ort` feature, by ONNX Runtime
//!   loaded dynamically ([`OrtBackend`]). Both load the same file.
//! - [`OracleSegmenter`]: the simulator's true label image, for oracle experiments only; it says so.
//! - [`preprocess`] / [`postprocess`]: exactly the training pipeline's resize, normalisation and colour order,
//!   argmax and upsampling, and colour overlays.
//! - [`refine`]: the (fast) colour guided filter on the class probabilities, guided by the image the network
//!   saw, before the argmax (on by default; `training/segtrain/refine.py` is the same computation).
//!
//! Label ids are `scenes::ObjectClass` ids (background 0, engine 1, funnel 2, oil bottle 3, cap 4, robot 5).

mod cnn;
mod error;
pub mod iou;
pub mod onnx;
mod oracle;
#[cfg(feature = "ort")]
mod ort_backend;
pub mod postprocess;
pub mod preprocess;
pub mod refine;
mod spec;

pub use cnn::{Backend, CnnSegmenter, PureRustBackend};
pub use error::SegmentationError;
pub use oracle::OracleSegmenter;
#[cfg(feature = "ort")]
pub use ort_backend::OrtBackend;
pub use spec::{ModelSpec, EXPECTED_CLASSES, EXPECTED_INPUT_SHAPE};

use image::GrayImage;
use robots::sensor::{Frame, FrameTruth};

/// Something that labels every pixel of a frame's RGB image.
pub trait Segmenter {
    /// Short name for logs and reports (e.g. `cnn (pure-rust)`, `oracle (ground truth)`).
    fn name(&self) -> String;

    /// True when the labels are the simulator's ground truth rather than a perception result.
    fn is_oracle(&self) -> bool;

    /// Class id per pixel of `frame.rgb` (same size). `truth` is read only by the oracle.
    ///
    /// # Errors
    /// [`SegmentationError`] for an image the model cannot take, an inference failure, or (oracle) no truth.
    fn segment(&mut self, frame: &Frame, truth: Option<&FrameTruth>) -> Result<GrayImage, SegmentationError>;
}
