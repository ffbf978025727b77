//! Writing a dataset directory:
//!
//! ```text
//! DIR/dataset.json              what was rendered (DatasetSummary)
//! DIR/train/rgb/000000.png      8-bit sRGB images, WxH
//! DIR/train/labels/000000.png   8-bit class ids (scenes::ObjectClass), WxH
//! DIR/heldout/rgb/..., DIR/heldout/labels/...
//! DIR/heldout_frames/           the first held-out samples as full 640x480 Kinect frames with truth
//!                               (robots::sensor frame directory), for `dsr segment --frames`
//! ```

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use robots::sensor::{FrameDirError, FrameDirWriter};
use scenes::ObjectClass;
use serde::{Deserialize, Serialize};

use super::layout::SceneFamily;
use super::sample::{render_sample, SampleError, SampleSpec};
use crate::render::RobotGeometry;

/// Name of the summary file in a dataset directory.
pub const DATASET_JSON: &str = "dataset.json";

/// What to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DatasetConfig {
    /// Total number of samples (train + held-out).
    pub images: usize,
    /// Master seed; sample `i` uses a seed derived from it and `i`.
    pub seed: u64,
    /// Output width, pixels (640 / integer).
    pub width: u32,
    /// Output height, pixels (480 / the same integer).
    pub height: u32,
    /// Fraction of samples in the held-out split (the last ones), 0..1.
    pub heldout_fraction: f64,
    /// How many held-out samples also go to `heldout_frames/` as full Kinect frames.
    pub heldout_frames: usize,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        Self { images: 3000, seed: 1, width: 320, height: 240, heldout_fraction: 0.15, heldout_frames: 24 }
    }
}

/// A split of the dataset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Training scenes ([`SceneFamily::Train`]).
    Train,
    /// Held-out scenes ([`SceneFamily::HeldOut`]).
    Heldout,
}

impl Split {
    /// Folder name.
    pub fn dir_name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Heldout => "heldout",
        }
    }
}

/// Contents of `dataset.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatasetSummary {
    /// Master seed.
    pub seed: u64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Samples in `train/`.
    pub train: usize,
    /// Samples in `heldout/`.
    pub heldout: usize,
    /// Class names by label id.
    pub classes: Vec<String>,
    /// Fraction of pixels of each class, train split.
    pub train_class_fraction: Vec<f64>,
    /// Fraction of pixels of each class, held-out split.
    pub heldout_class_fraction: Vec<f64>,
    /// Clutter kinds of the training scenes.
    pub train_clutter: Vec<String>,
    /// Clutter kinds of the held-out scenes.
    pub heldout_clutter: Vec<String>,
    /// How the images were made, in words.
    pub notes: String,
}

/// Why a dataset could not be written.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A sample failed to render.
    #[error("sample {index}: {source}")]
    Sample {
        /// Sample index.
        index: usize,
        /// Cause.
        source: SampleError,
    },
    /// A file could not be written.
    #[error("writing {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Cause.
        message: String,
    },
    /// The held-out frame directory could not be written.
    #[error(transparent)]
    Frames(#[from] FrameDirError),
    /// Bad configuration.
    #[error("bad dataset configuration: {0}")]
    Config(String),
}

fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

const NUM_CLASSES: usize = 6;

/// Renders and writes the dataset into `out` (created if needed); `progress` is called once per finished
/// sample with the number done so far. Samples render in parallel; each is fully determined by
/// (`cfg.seed`, index), so the output does not depend on the thread count.
///
/// # Errors
/// [`DatasetError`] for a bad configuration, a sample that cannot be drawn, or a file that cannot be written.
pub fn write_dataset(
    cfg: &DatasetConfig,
    out: &Path,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<DatasetSummary, DatasetError> {
    if cfg.images < 2 || !(0.0..1.0).contains(&cfg.heldout_fraction) {
        return Err(DatasetError::Config(format!(
            "need at least 2 images and a held-out fraction in [0, 1), got {} and {}",
            cfg.images, cfg.heldout_fraction
        )));
    }
    if cfg.width == 0
        || 640 % cfg.width != 0
        || 480 % cfg.height.max(1) != 0
        || 640 / cfg.width != 480 / cfg.height
    {
        return Err(DatasetError::Config(format!(
            "size {}x{} is not 640x480 divided by an integer",
            cfg.width, cfg.height
        )));
    }
    let heldout = ((cfg.images as f64 * cfg.heldout_fraction).round() as usize).clamp(1, cfg.images - 1);
    let train = cfg.images - heldout;
    for split in [Split::Train, Split::Heldout] {
        for sub in ["rgb", "labels"] {
            let d = out.join(split.dir_name()).join(sub);
            std::fs::create_dir_all(&d)
                .map_err(|e| DatasetError::Write { path: d.clone(), message: e.to_string() })?;
        }
    }
    let system = robots::models::system();
    let robot = RobotGeometry::new(&system.tree);
    let done = AtomicUsize::new(0);
    let keep_frames = cfg.heldout_frames.min(heldout);
    type Counts = [u64; NUM_CLASSES];
    let results: Vec<Result<(Split, Counts, Option<_>), DatasetError>> = (0..cfg.images)
        .into_par_iter()
        .map(|i| {
            let (split, family, k) = if i < train {
                (Split::Train, SceneFamily::Train, i)
            } else {
                (Split::Heldout, SceneFamily::HeldOut, i - train)
            };
            let spec = SampleSpec {
                index: i as u64,
                seed: splitmix64(cfg.seed ^ splitmix64(i as u64)),
                family,
                width: cfg.width,
                height: cfg.height,
            };
            let s = render_sample(&spec, &system, &robot)
                .map_err(|source| DatasetError::Sample { index: i, source })?;
            let name = format!("{k:06}.png");
            let dir = out.join(split.dir_name());
            for (path, res) in [
                (dir.join("rgb").join(&name), s.rgb.save(dir.join("rgb").join(&name))),
                (dir.join("labels").join(&name), s.labels.save(dir.join("labels").join(&name))),
            ] {
                res.map_err(|e| DatasetError::Write { path, message: e.to_string() })?;
            }
            let mut counts = [0u64; NUM_CLASSES];
            for &l in s.labels.as_raw() {
                counts[(l as usize).min(NUM_CLASSES - 1)] += 1;
            }
            progress(done.fetch_add(1, Ordering::Relaxed) + 1);
            let keep = (split == Split::Heldout && k < keep_frames).then_some((k, s.frame, s.truth));
            Ok((split, counts, keep))
        })
        .collect();
    let mut frames = Vec::new();
    let mut totals = [[0u64; NUM_CLASSES]; 2];
    for r in results {
        let (split, counts, keep) = r?;
        let t = &mut totals[(split == Split::Heldout) as usize];
        for c in 0..NUM_CLASSES {
            t[c] += counts[c];
        }
        frames.extend(keep);
    }
    if !frames.is_empty() {
        frames.sort_by_key(|f| f.0);
        let mut w = FrameDirWriter::create(out.join("heldout_frames"))?;
        for (k, mut frame, truth) in frames {
            frame.index = k as u64;
            w.write(&frame, &truth)?;
        }
    }
    let frac = |t: &[u64; NUM_CLASSES]| {
        let n = t.iter().sum::<u64>().max(1) as f64;
        t.iter().map(|&c| c as f64 / n).collect::<Vec<_>>()
    };
    let summary = DatasetSummary {
        seed: cfg.seed,
        width: cfg.width,
        height: cfg.height,
        train,
        heldout,
        classes: (0..NUM_CLASSES as u8)
            .map(|i| ObjectClass::from_id(i).map(|c| c.name().to_string()).unwrap_or_default())
            .collect(),
        train_class_fraction: frac(&totals[0]),
        heldout_class_fraction: frac(&totals[1]),
        train_clutter: SceneFamily::Train.clutter_kinds().iter().map(|s| s.to_string()).collect(),
        heldout_clutter: SceneFamily::HeldOut.clutter_kinds().iter().map(|s| s.to_string()).collect(),
        notes: "Kinect1 RGB (perturbed rig, simulator exposure and pixel noise) rendered at 640x480, reduced by \
                an integer box mean (RGB) and majority vote (labels). Held-out: unseen clutter kinds, funnel and \
                bottle clustered near the engine, denser clutter."
            .to_string(),
    };
    let path = out.join(DATASET_JSON);
    let json = serde_json::to_string_pretty(&summary)
        .map_err(|e| DatasetError::Write { path: path.clone(), message: e.to_string() })?;
    std::fs::write(&path, json).map_err(|e| DatasetError::Write { path, message: e.to_string() })?;
    Ok(summary)
}
