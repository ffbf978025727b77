//! The network segmenter: pre-processing, an inference backend, the guided-filter refinement, argmax and
//! upsampling.

use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage};
use robots::sensor::{Frame, FrameTruth};

use super::onnx::{OnnxError, OnnxModel, Tensor};
use super::postprocess::{argmax_labels, upsample_labels, upsample_logits_argmax, Upsampling};
use super::preprocess::network_input;
use super::refine::{softmax_planes, GuidedFilter, Refinement};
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
    refinement: Refinement,
    flip_average: bool,
    /// The guided filter's buffers, kept between frames (built on first use, rebuilt when the
    /// refinement changes).
    filter: Option<GuidedFilter>,
}

impl CnnSegmenter<PureRustBackend> {
    /// Loads `path` for the pure-Rust interpreter.
    ///
    /// # Errors
    /// [`SegmentationError::ModelMissing`], [`SegmentationError::ModelCorrupt`] or
    /// [`SegmentationError::ModelShape`], each naming the file and the expected shapes.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SegmentationError> {
        let (model, spec) = load_checked(path.as_ref())?;
        Ok(Self::with_backend(spec, PureRustBackend { model }))
    }
}

impl<B: Backend> CnnSegmenter<B> {
    /// A segmenter from a checked spec and a backend.
    pub fn with_backend(spec: ModelSpec, backend: B) -> Self {
        Self {
            spec,
            backend,
            upsampling: Upsampling::default(),
            refinement: Refinement::default(),
            flip_average: false,
            filter: None,
        }
    }

    /// The same segmenter with (or without) flip averaging: the network also runs on the image mirrored
    /// left to right, and the two class-probability maps (the mirror's mirrored back) are averaged before
    /// the refinement and the argmax. Twice the inference time; held-out mean IoU 0.950 -> 0.954 for the
    /// shipped model (models/MODEL_CARD.md). Off by default.
    pub fn with_flip_average(mut self, on: bool) -> Self {
        self.flip_average = on;
        self
    }

    /// Whether flip averaging is on.
    pub fn flip_average(&self) -> bool {
        self.flip_average
    }

    /// The same segmenter with another refinement of the network's output (default
    /// [`Refinement::default`]: the guided filter with the parameters the shipped model was tuned with).
    pub fn with_refinement(mut self, refinement: Refinement) -> Self {
        self.refinement = refinement;
        self.filter = None;
        self
    }

    /// How the network's output is refined before the argmax.
    pub fn refinement(&self) -> Refinement {
        self.refinement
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

    /// Per-class scores `[1, C, H, W]` at the model size for `rgb` and the reduction factor: the logits; with
    /// flip averaging the mean class probabilities of the image and its mirror; with [`Refinement::Guided`]
    /// the class probabilities refined by the guided filter (guided by the network-size image the model
    /// saw). The argmax of any of them is the label.
    ///
    /// # Errors
    /// As [`CnnSegmenter::logits`].
    pub fn scores(&mut self, rgb: &RgbImage) -> Result<(Vec<f32>, u32), SegmentationError> {
        let (input, factor) = network_input(rgb, &self.spec)?;
        let (c, w, h) = (self.spec.num_classes(), self.spec.width as usize, self.spec.height as usize);
        let n = w * h;
        // The guide: the input's colours back in 0..1 (undoing the normalisation), before the backend takes it.
        let guide: Option<Vec<f32>> = match self.refinement {
            Refinement::None => None,
            Refinement::Guided(_) => Some(
                input
                    .chunks_exact(n)
                    .enumerate()
                    .flat_map(|(k, plane)| {
                        let (m, s) = (self.spec.mean[k], self.spec.std[k]);
                        plane.iter().map(move |x| x * s + m)
                    })
                    .collect(),
            ),
        };
        let mirrored = self.flip_average.then(|| mirror_rows(input.clone(), w));
        let mut scores = self.backend.infer(input, &self.spec)?;
        // Both the averaging and the refinement work on probabilities; the plain argmax takes the logits.
        if mirrored.is_some() || guide.is_some() {
            softmax_planes(&mut scores, c, n);
        }
        if let Some(m) = mirrored {
            let mut other = mirror_rows(self.backend.infer(m, &self.spec)?, w);
            softmax_planes(&mut other, c, n);
            scores.iter_mut().zip(&other).for_each(|(a, b)| *a = 0.5 * (*a + b));
        }
        if let (Refinement::Guided(params), Some(g)) = (self.refinement, guide) {
            let (g0, rest) = g.split_at(n);
            let (g1, g2) = rest.split_at(n);
            self.filter.get_or_insert_with(|| GuidedFilter::new(w, h, params)).apply(
                [g0, g1, g2],
                &mut scores,
                c,
            );
        }
        Ok((scores, factor))
    }

    /// Class id per pixel of `rgb` (same size): the argmax of [`CnnSegmenter::scores`], upsampled from the
    /// network size as [`Self::upsampling`] says.
    ///
    /// # Errors
    /// As [`CnnSegmenter::logits`].
    pub fn segment_rgb(&mut self, rgb: &RgbImage) -> Result<GrayImage, SegmentationError> {
        let (scores, factor) = self.scores(rgb)?;
        let (c, w, h) = (self.spec.num_classes(), self.spec.width, self.spec.height);
        Ok(match self.upsampling {
            Upsampling::Nearest => upsample_labels(&argmax_labels(&scores, c, w, h), factor),
            Upsampling::Bilinear => upsample_logits_argmax(&scores, c, w, h, factor),
        })
    }
}

/// Planes of rows `w` wide (any number of planes), each row reversed: the image mirrored left to right.
fn mirror_rows(mut planes: Vec<f32>, w: usize) -> Vec<f32> {
    planes.chunks_exact_mut(w).for_each(<[f32]>::reverse);
    planes
}

impl<B: Backend> Segmenter for CnnSegmenter<B> {
    fn name(&self) -> String {
        format!(
            "cnn ({}, {}, {}{}, {} upsampling)",
            self.backend.engine(),
            self.spec.path.display(),
            if self.flip_average { "flip-averaged, " } else { "" },
            self.refinement.describe(),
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
