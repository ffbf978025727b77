//! Microsoft 7-Scenes sequences: `frame-XXXXXX.depth.png` (16-bit mm, 0 and 65535 invalid),
//! `frame-XXXXXX.color.png`, `frame-XXXXXX.pose.txt` (4x4 camera-to-world, row-major).
//!
//! Colour is not registered to depth in 7-Scenes and no colour calibration ships with it, so frames carry
//! depth and reference poses only.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};
use robots::{CameraModel, Intrinsics};

use super::images::load_depth;
use super::{Sequence, SequenceFrame};
use crate::fusion::error::FusionError;
use crate::fusion::pipeline::SensorSetup;

/// Frame rate of the Kinect recordings, used to make time stamps, Hz.
const FPS: f64 = 30.0;

/// A 7-Scenes frame directory.
#[derive(Debug)]
pub struct SevenScenesSequence {
    dir: PathBuf,
    camera: CameraModel,
    frames: Vec<u64>,
}

fn stem(n: u64) -> String {
    format!("frame-{n:06}")
}

impl SevenScenesSequence {
    /// True when `dir` holds at least one `frame-*.depth.png`.
    pub fn looks_like(dir: &Path) -> bool {
        std::fs::read_dir(dir)
            .map(|rd| rd.flatten().any(|e| e.file_name().to_string_lossy().ends_with(".depth.png")))
            .unwrap_or(false)
    }

    /// The 7-Scenes depth camera: 640x480, f = 585, c = (320, 240).
    pub fn default_camera() -> CameraModel {
        CameraModel::pinhole(Intrinsics {
            width: 640,
            height: 480,
            fx: 585.0,
            fy: 585.0,
            cx: 320.0,
            cy: 240.0,
        })
    }

    /// Opens `dir`; intrinsics come from `camera-intrinsics.txt` (3x3 K) in `dir` or its parent when
    /// present, else [`SevenScenesSequence::default_camera`].
    ///
    /// # Errors
    /// [`FusionError::NoFrames`] without depth frames; a malformed intrinsics file, naming it.
    pub fn open(dir: &Path) -> Result<Self, FusionError> {
        let rd = std::fs::read_dir(dir).map_err(FusionError::io(dir))?;
        let mut frames: Vec<u64> = rd
            .flatten()
            .filter_map(|e| {
                let name = e.file_name().to_string_lossy().to_string();
                name.strip_prefix("frame-")?.strip_suffix(".depth.png")?.parse().ok()
            })
            .collect();
        frames.sort_unstable();
        if frames.is_empty() {
            return Err(FusionError::NoFrames { path: dir.to_path_buf(), what: "frame-*.depth.png".into() });
        }
        let mut camera = Self::default_camera();
        for k in [dir.join("camera-intrinsics.txt"), dir.join("..").join("camera-intrinsics.txt")] {
            if k.is_file() {
                let m = read_matrix(&k, 3)?;
                camera.intrinsics.fx = m[0];
                camera.intrinsics.cx = m[2];
                camera.intrinsics.fy = m[4];
                camera.intrinsics.cy = m[5];
                break;
            }
        }
        Ok(Self { dir: dir.to_path_buf(), camera, frames })
    }
}

fn read_matrix(path: &Path, n: usize) -> Result<Vec<f64>, FusionError> {
    let text = std::fs::read_to_string(path).map_err(FusionError::io(path))?;
    let values: Result<Vec<f64>, _> = text.split_whitespace().map(str::parse::<f64>).collect();
    let values = values.map_err(|e| FusionError::Parse {
        path: path.to_path_buf(),
        line: 0,
        message: e.to_string(),
    })?;
    if values.len() != n * n || values.iter().any(|v| !v.is_finite()) {
        return Err(FusionError::Parse {
            path: path.to_path_buf(),
            line: 0,
            message: format!("expected {} finite numbers ({n}x{n}), found {}", n * n, values.len()),
        });
    }
    Ok(values)
}

/// A 4x4 camera-to-world matrix file as a rigid `T_world_camera` (rotation re-orthonormalised: 7-Scenes
/// matrices carry a scale of about 1e-4).
pub fn read_pose_matrix(path: &Path) -> Result<Isometry3<f64>, FusionError> {
    let m = read_matrix(path, 4)?;
    let r = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
    let rot = Rotation3::from_matrix(&r);
    Ok(Isometry3::from_parts(
        Translation3::new(m[3], m[7], m[11]),
        UnitQuaternion::from_rotation_matrix(&rot),
    ))
}

impl Sequence for SevenScenesSequence {
    fn describe(&self) -> String {
        format!("7-Scenes sequence {}", self.dir.display())
    }

    fn len(&self) -> usize {
        self.frames.len()
    }

    fn setup(&self) -> SensorSetup {
        SensorSetup::registered(self.camera)
    }

    fn read(&self, i: usize) -> Result<SequenceFrame, FusionError> {
        let n = *self.frames.get(i).ok_or_else(|| FusionError::NoFrames {
            path: self.dir.clone(),
            what: format!("frame {i} (the sequence has {})", self.frames.len()),
        })?;
        let depth = load_depth(&self.dir.join(format!("{}.depth.png", stem(n))))?;
        let pose_path = self.dir.join(format!("{}.pose.txt", stem(n)));
        let pose = if pose_path.is_file() { Some(read_pose_matrix(&pose_path)?) } else { None };
        Ok(SequenceFrame {
            index: n,
            time_s: n as f64 / FPS,
            depth,
            depth_scale_m: 0.001,
            rgb: None,
            labels: None,
            t_world_camera_truth: pose,
            t_world_prior: None,
            joints: None,
        })
    }
}
