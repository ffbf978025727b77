//! The network segmenter: pre-processing, an inference backend, argmax and upsampling.

use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage};
use robots::sensor::{Frame, FrameTruth};

use super::onnx::{OnnxError, OnnxModel, Tensor};
use super::postprocess::{argmax_labels, upsample_labels, upsample_logits_argmax, Upsampling};
use super::preprocess::network_input;
use super::{ModelSpec, SegmentationError, Segmenter, EXPECTED_CLASSES, EXPECTED_INPUT_SHAPE};

/// An inference engine for a segmentation model.
pub trait Backend {
    /// Engine name (`pure-rust`, `ort`).
    fn engine(&self) -> &'static str;

    /// Logits `[1, C, H, W]` row-major for one input `[1, 3, H, W]` row-major.
    ///
    /// # Errors
    /// [`SegmentationError::Inference`] naming the model file.
    fn infer(&mut self, input: Vec<f32>, spec: &ModelSpec) -> Result<Vec<f32>, SegmentationError>;
}

/// Reads a model file with the pure-Rust decoder and checks it against the contract; shared by both backends
/// so that they reject exactly the same files with the same messages.
pub(crate) fn load_checked(path: &Path) -> Result<(OnnxModel, ModelSpec), SegmentationError> {
    let expected_input = EXPECTED_INPUT_SHAPE;
    let classes = EXPECTED_CLASSES.len();
    let model = OnnxModel::load(path).map_err(|e| match e {
        OnnxError::Read { path, source } => {
            SegmentationError::ModelMissing { path, message: source.to_string(), expected_input, classes }
        }
        other => SegmentationError::ModelCorrupt {
            path: path.to_path_buf(),
            message: other.to_string(),
            expected_input,
            classes,
        },
    })?;
    let spec = ModelSpec::from_graph(path, &model.inputs, &model.outputs, &model.metadata)?;
    Ok((model, spec))
}

/// The pure-Rust interpreter ([`super::onnx`]).
#[derive(Clone, Debug)]
pub struct PureRustBackend {
    model: OnnxModel,
}

impl PureRustBackend {
    /// The interpreter's view of the model.
    pub fn model(&self) -> &OnnxModel {
        &self.model
    }
}

impl Backend for PureRustBackend {
    fn engine(&self) -> &'static str {
        "pure-rust"
    }

    fn infer(&mut self, input: Vec<f32>, spec: &ModelSpec) -> Result<Vec<f32>, SegmentationError> {
        let x = Tensor::F32 { shape: spec.input_shape().to_vec(), data: input };
        let inference = |message: String| SegmentationError::Inference { path: spec.path.clone(), message };
        let mut out =
            self.model.run(vec![(spec.input_name.clone(), x)]).map_err(|e| inference(e.to_string()))?;
        match out.remove(0) {
            Tensor::F32 { shape, data }
                if shape == [1, spec.num_classes(), spec.height as usize, spec.width as usize] =>
            {
                Ok(data)
            }
            t => Err(inference(format!("output is {} {:?}", t.type_name(), t.shape()))),
        }
    }
}

/// A trained segmentation network behind a [`Backend`].
#[derive(Debug)]
pub struct CnnSegmenter<B: Backend> {
    spec: ModelSpec,
    backend: B,
    upsampling: Upsampling,
}

impl CnnSegmenter<PureRustBackend> {
    /// Loads `path` for the pure-Rust interpreter.
    ///
    /// # Errors
    /// [`SegmentationError::ModelMissing`], [`SegmentationError::ModelCorrupt`] or
    /// [`SegmentationError::ModelShape`], each naming the file and the expected shapes.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SegmentationError> {
        let (model, spec) = load_checked(path.as_ref())?;
        Ok(Self { spec, backend: PureRustBackend { model }, upsampling: Upsampling::default() })
    }
}

impl<B: Backend> CnnSegmenter<B> {
    /// A segmenter from a checked spec and a backend.
    pub fn with_backend(spec: ModelSpec, backend: B) -> Self {
        Self { spec, backend, upsampling: Upsampling::default() }
    }

    /// The same segmenter with another network-to-frame upsampling (default [`Upsampling::Bilinear`]).
    pub fn with_upsampling(mut self, upsampling: Upsampling) -> Self {
        self.upsampling = upsampling;
        self
    }

    /// How network-size outputs become frame-size labels.
    pub fn upsampling(&self) -> Upsampling {
        self.upsampling
    }

    /// The model contract.
    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }

    /// The model file.
    pub fn path(&self) -> &PathBuf {
        &self.spec.path
    }

    /// The backend.
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// Raw logits `[1, C, H, W]` at the model size for `rgb`, and the reduction factor applied.
    ///
    /// # Errors
    /// [`SegmentationError::ImageSize`] or [`SegmentationError::Inference`].
    pub fn logits(&mut self, rgb: &RgbImage) -> Result<(Vec<f32>, u32), SegmentationError> {
        let (input, factor) = network_input(rgb, &self.spec)?;
        Ok((self.backend.infer(input, &self.spec)?, factor))
    }

    /// Class id per pixel of `rgb` (same size), upsampled from the network size as [`Self::upsampling`] says.
    ///
    /// # Errors
    /// As [`CnnSegmenter::logits`].
    pub fn segment_rgb(&mut self, rgb: &RgbImage) -> Result<GrayImage, SegmentationError> {
        let (logits, factor) = self.logits(rgb)?;
        let (c, w, h) = (self.spec.num_classes(), self.spec.width, self.spec.height);
        Ok(match self.upsampling {
            Upsampling::Nearest => upsample_labels(&argmax_labels(&logits, c, w, h), factor),
            Upsampling::Bilinear => upsample_logits_argmax(&logits, c, w, h, factor),
        })
    }
}

impl<B: Backend> Segmenter for CnnSegmenter<B> {
    fn name(&self) -> String {
        format!(
            "cnn ({}, {}, {} upsampling)",
            self.backend.engine(),
            self.spec.path.display(),
            self.upsampling.name()
        )
    }

    fn is_oracle(&self) -> bool {
        false
    }

    fn segment(
        &mut self,
        frame: &Frame,
        _truth: Option<&FrameTruth>,
    ) -> Result<GrayImage, SegmentationError> {
        self.segment_rgb(&frame.rgb)
    }
}
