//! ONNX Runtime backend (feature `ort`): `libonnxruntime` loaded at run time from `ORT_DYLIB_PATH` (the PyPI
//! `onnxruntime` wheel's `onnxruntime/capi/libonnxruntime.so.<version>`), or a path given explicitly.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ort::environment::Environment;
use ort::session::Session;
use ort::value::Tensor;

use super::cnn::{load_checked, Backend, CnnSegmenter};
use super::{ModelSpec, SegmentationError};

/// The process-wide ONNX Runtime environment (the library can be loaded once per process).
static ENV: OnceLock<Result<Environment, String>> = OnceLock::new();

fn environment(dylib: &Path) -> Result<&'static Environment, String> {
    ENV.get_or_init(|| {
        let builder = ort::init_from(dylib).map_err(|e| format!("loading {}: {e}", dylib.display()))?;
        builder.build().map_err(|e| format!("creating the ONNX Runtime environment: {e}"))
    })
    .as_ref()
    .map_err(Clone::clone)
}

/// The library path: `dylib`, else `ORT_DYLIB_PATH`.
pub fn dylib_path(dylib: Option<&Path>) -> Option<PathBuf> {
    dylib.map(Path::to_path_buf).or_else(|| std::env::var_os("ORT_DYLIB_PATH").map(PathBuf::from))
}

/// An ONNX Runtime session on the CPU execution provider.
#[derive(Debug)]
pub struct OrtBackend {
    session: Session,
    threads: usize,
}

impl OrtBackend {
    /// Loads `path` into ONNX Runtime (after the same contract checks as the pure-Rust backend) with
    /// `intra_threads` threads (1 is fastest for these small nets on 2 cores); `dylib` overrides
    /// `ORT_DYLIB_PATH`.
    ///
    /// # Errors
    /// The contract errors of [`CnnSegmenter::load`], or [`SegmentationError::Inference`] when the library
    /// cannot be found or loaded or the session cannot be created.
    pub fn load(
        path: impl AsRef<Path>,
        dylib: Option<&Path>,
        intra_threads: usize,
    ) -> Result<CnnSegmenter<OrtBackend>, SegmentationError> {
        let path = path.as_ref();
        let (_, spec) = load_checked(path)?;
        let fail = |message: String| SegmentationError::Inference { path: path.to_path_buf(), message };
        let lib = dylib_path(dylib).ok_or_else(|| {
            fail("ONNX Runtime library not given: set ORT_DYLIB_PATH to libonnxruntime.so.* (tools/ort/install.sh)".into())
        })?;
        let env = environment(&lib).map_err(fail)?;
        let session = Session::builder(env)
            .map_err(|e| fail(e.to_string()))?
            .with_intra_threads(intra_threads.max(1))
            .map_err(|e| fail(e.to_string()))?
            .commit_from_file(path)
            .map_err(|e| fail(e.to_string()))?;
        Ok(CnnSegmenter::with_backend(spec, OrtBackend { session, threads: intra_threads.max(1) }))
    }
}

impl OrtBackend {
    /// Intra-op threads of the session.
    pub fn threads(&self) -> usize {
        self.threads
    }
}

impl Backend for OrtBackend {
    fn engine(&self) -> &'static str {
        "ort"
    }

    fn infer(&mut self, input: Vec<f32>, spec: &ModelSpec) -> Result<Vec<f32>, SegmentationError> {
        let fail = |message: String| SegmentationError::Inference { path: spec.path.clone(), message };
        let x = Tensor::from_array((spec.input_shape(), input)).map_err(|e| fail(e.to_string()))?;
        let outputs =
            self.session.run(ort::inputs![spec.input_name.as_str() => x]).map_err(|e| fail(e.to_string()))?;
        let (shape, data) = outputs[0].try_extract_tensor::<f32>().map_err(|e| fail(e.to_string()))?;
        let want = [1, spec.num_classes() as i64, spec.height as i64, spec.width as i64];
        if shape.iter().copied().collect::<Vec<i64>>() != want {
            return Err(fail(format!("output shape {shape:?}, expected {want:?}")));
        }
        Ok(data.to_vec())
    }
}
