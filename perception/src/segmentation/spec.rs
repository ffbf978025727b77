//! The segmentation model contract: what a model file must declare and how its input is made.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::onnx::ValueInfo;
use super::SegmentationError;

/// Input shape of the shipped models, NCHW: one 320x240 RGB image.
pub const EXPECTED_INPUT_SHAPE: [usize; 4] = [1, 3, 240, 320];

/// Class names by label id, as the model must list them (`scenes::ObjectClass` order).
pub const EXPECTED_CLASSES: [&str; 6] = ["background", "engine", "funnel", "oil_bottle", "cap", "robot"];

/// What the segmenter needs to know about a model, read from its graph and `metadata_props`
/// (`segicp.input_width`, `segicp.input_height`, `segicp.mean`, `segicp.std`, `segicp.classes`,
/// `segicp.color_order` = `RGB`), checked against the graph's declared shapes.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelSpec {
    /// The model file.
    pub path: PathBuf,
    /// Graph input name.
    pub input_name: String,
    /// Graph output name.
    pub output_name: String,
    /// Network input width, pixels.
    pub width: u32,
    /// Network input height, pixels.
    pub height: u32,
    /// Per-channel mean subtracted after scaling to [0, 1], RGB order.
    pub mean: [f32; 3],
    /// Per-channel standard deviation divided by, RGB order.
    pub std: [f32; 3],
    /// Class names by label id.
    pub classes: Vec<String>,
    /// Training variant, if recorded.
    pub variant: Option<String>,
}

impl ModelSpec {
    /// Number of classes (output channels).
    pub fn num_classes(&self) -> usize {
        self.classes.len()
    }

    /// The expected input shape `[1, 3, height, width]`.
    pub fn input_shape(&self) -> [usize; 4] {
        [1, 3, self.height as usize, self.width as usize]
    }

    /// Reads and checks the contract from a model's graph inputs, outputs and metadata.
    ///
    /// # Errors
    /// [`SegmentationError::ModelShape`] naming the file, what is wrong and the expected shapes.
    pub fn from_graph(
        path: &Path,
        inputs: &[ValueInfo],
        outputs: &[ValueInfo],
        metadata: &HashMap<String, String>,
    ) -> Result<Self, SegmentationError> {
        let shape_err = |message: String, w: usize, h: usize| SegmentationError::ModelShape {
            path: path.to_path_buf(),
            message,
            expected_input: vec![1, 3, h, w],
            expected_output: vec![1, EXPECTED_CLASSES.len(), h, w],
        };
        let [_, _, h0, w0] = EXPECTED_INPUT_SHAPE;
        let get = |k: &str| {
            metadata.get(k).ok_or_else(|| {
                shape_err(
                    format!("metadata_props lacks `{k}` (the training export writes segicp.input_width/height, mean, std, classes, color_order)"),
                    w0,
                    h0,
                )
            })
        };
        let num = |k: &str| -> Result<u32, SegmentationError> {
            get(k)?
                .trim()
                .parse()
                .map_err(|_| shape_err(format!("metadata `{k}` is not a positive integer"), w0, h0))
        };
        let triple = |k: &str| -> Result<[f32; 3], SegmentationError> {
            let v: Vec<f32> = get(k)?.split(',').filter_map(|s| s.trim().parse().ok()).collect();
            match v.as_slice() {
                [a, b, c] => Ok([*a, *b, *c]),
                _ => Err(shape_err(format!("metadata `{k}` must be three comma-separated numbers"), w0, h0)),
            }
        };
        let (width, height) = (num("segicp.input_width")?, num("segicp.input_height")?);
        let (w, h) = (width as usize, height as usize);
        if get("segicp.color_order")?.trim() != "RGB" {
            return Err(shape_err("metadata `segicp.color_order` must be RGB".into(), w, h));
        }
        let classes: Vec<String> = get("segicp.classes")?.split(',').map(|s| s.trim().to_string()).collect();
        if classes != EXPECTED_CLASSES {
            return Err(shape_err(format!("classes {classes:?}, expected {EXPECTED_CLASSES:?}"), w, h));
        }
        let (mean, std) = (triple("segicp.mean")?, triple("segicp.std")?);
        if std.iter().any(|&s| s <= 0.0) {
            return Err(shape_err(format!("metadata std {std:?} must be positive"), w, h));
        }
        let [input] = inputs else {
            return Err(shape_err(format!("{} graph inputs, expected 1", inputs.len()), w, h));
        };
        let [output] = outputs else {
            return Err(shape_err(format!("{} graph outputs, expected 1", outputs.len()), w, h));
        };
        let want_in = [Some(1), Some(3), Some(h), Some(w)];
        if input.elem_type != 1 || input.dims != want_in {
            return Err(shape_err(
                format!(
                    "input `{}` is {} {:?}",
                    input.name,
                    elem_name(input.elem_type),
                    dims_str(&input.dims)
                ),
                w,
                h,
            ));
        }
        let want_out = [Some(1), Some(EXPECTED_CLASSES.len()), Some(h), Some(w)];
        if output.elem_type != 1 || output.dims != want_out {
            return Err(shape_err(
                format!(
                    "output `{}` is {} {:?}",
                    output.name,
                    elem_name(output.elem_type),
                    dims_str(&output.dims)
                ),
                w,
                h,
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            input_name: input.name.clone(),
            output_name: output.name.clone(),
            width,
            height,
            mean,
            std,
            classes,
            variant: metadata.get("segicp.variant").cloned(),
        })
    }
}

fn elem_name(t: i32) -> String {
    match t {
        1 => "float32".into(),
        7 => "int64".into(),
        10 => "float16".into(),
        11 => "float64".into(),
        other => format!("element type {other}"),
    }
}

fn dims_str(d: &[Option<usize>]) -> Vec<String> {
    d.iter().map(|x| x.map(|v| v.to_string()).unwrap_or_else(|| "?".into())).collect()
}
