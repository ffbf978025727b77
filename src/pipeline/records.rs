//! Result records (one JSON line per frame × object × method, or per trial), the only input of reports.

use std::io::Write;
use std::path::Path;

use anyhow::Context;
use perception::registration::PoseError;
use perception::registration::SelectionMetric;
use robots::sensor::PoseRecord;
use serde::{Deserialize, Serialize};

use super::estimate::{CalibrationSource, LabelSource, Method};

/// One pose estimate of one object in one frame, scored against the simulator's truth.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PoseRecordLine {
    /// Experiment or command that produced it.
    pub experiment: String,
    /// Scene name.
    pub scene: String,
    /// Scene/sensor seed.
    pub seed: u64,
    /// Frame index within the sequence.
    pub frame: u64,
    /// Object name.
    pub object: String,
    /// Registration method.
    pub method: Method,
    /// Where labels came from (oracle = true label images).
    pub labels: LabelSource,
    /// Where the camera parameters came from.
    pub calibration: CalibrationSource,
    /// Estimated `T_world_object`, when there is one.
    pub estimate: Option<PoseRecord>,
    /// Why there is no estimate.
    pub failure: Option<String>,
    /// Error vs truth (symmetry-aware where the object is symmetric).
    pub error: Option<PoseError>,
    /// The paper's success test (< 50 mm and < 15°).
    pub success: bool,
    /// The estimator's model-to-scene agreement at the chosen pose (what it selected by; no truth involved).
    pub metric: Option<SelectionMetric>,
    /// Points in the crop.
    pub crop_points: usize,
    /// Registration wall time, ms (crop + candidates + ICP + selection).
    pub ms: f64,
    /// Package version.
    pub version: String,
}

/// Appends records to a `results.jsonl` file (created with its directory).
pub fn write_jsonl<T: Serialize>(path: &Path, records: &[T]) -> anyhow::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
    );
    for r in records {
        serde_json::to_writer(&mut f, r)?;
        f.write_all(b"\n")?;
    }
    f.flush()?;
    Ok(())
}

/// Mean and standard deviation (population); (NaN, NaN) when empty.
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}
