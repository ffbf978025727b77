//! Reading RGB-D sequences (simulator frame directories, TUM RGB-D, 7-Scenes) and writing fusion results
//! (labelled PLY clouds, per-object crops, TUM trajectories written frame by frame).

mod images;
mod ply;
mod seven_scenes;
mod sim_dir;
mod tum;

pub use ply::{
    map_to_cloud, write_crops, write_surfels_ply, write_surfels_ply_file, REGISTRATION_MIN_CONFIDENCE,
};
pub use seven_scenes::SevenScenesSequence;
pub use sim_dir::{head_prior, RigChoice, SimSequence};
pub use tum::{read_tum_trajectory, TrajectoryWriter, TumSequence};

use image::{GrayImage, RgbImage};
use nalgebra::Isometry3;
use robots::sensor::{DepthImage, JointState};

use super::error::FusionError;
use super::pipeline::{FrameInput, SensorSetup};

/// One frame of a recorded sequence, owned.
#[derive(Clone, Debug)]
pub struct SequenceFrame {
    /// Frame number.
    pub index: u64,
    /// Time stamp, seconds.
    pub time_s: f64,
    /// Depth image (depth camera); 0 and 65535 invalid.
    pub depth: DepthImage,
    /// Metres per depth unit.
    pub depth_scale_m: f32,
    /// Colour image, if the sequence has usable colour.
    pub rgb: Option<RgbImage>,
    /// Label image, if labels were asked for and exist.
    pub labels: Option<GrayImage>,
    /// Reference `T_world_camera` of the depth camera, if the sequence has one.
    pub t_world_camera_truth: Option<Isometry3<f64>>,
    /// A prior `T_world_camera` (e.g. head kinematics), if the source gives one.
    pub t_world_prior: Option<Isometry3<f64>>,
    /// Robot joint state, if any.
    pub joints: Option<JointState>,
}

impl SequenceFrame {
    /// The pipeline input borrowing this frame.
    pub fn input(&self) -> FrameInput<'_> {
        FrameInput {
            index: self.index,
            time_s: self.time_s,
            depth: &self.depth,
            depth_scale_m: self.depth_scale_m,
            rgb: self.rgb.as_ref(),
            labels: self.labels.as_ref(),
            t_world_prior: self.t_world_prior,
        }
    }
}

/// A sequence of RGB-D frames on disk.
pub trait Sequence {
    /// Short description (format and directory).
    fn describe(&self) -> String;
    /// Number of frames.
    fn len(&self) -> usize;
    /// True without frames.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The cameras.
    fn setup(&self) -> SensorSetup;
    /// Reads frame `i` (file order).
    ///
    /// # Errors
    /// Missing or undecodable files, naming them.
    fn read(&self, i: usize) -> Result<SequenceFrame, FusionError>;
}

/// Opens whatever sequence format `dir` holds: a simulator frame directory (`frames.jsonl`), TUM RGB-D
/// (`depth.txt`) or 7-Scenes (`frame-000000.depth.png`, directly or in `rgbd-frames/`).
///
/// # Errors
/// [`FusionError::NoFrames`] when no format is recognised, or the format's own errors.
pub fn open_sequence(
    dir: &std::path::Path,
    labels: bool,
    rig: RigChoice,
) -> Result<Box<dyn Sequence>, FusionError> {
    if dir.join(robots::sensor::FRAMES_JSONL).is_file() {
        return Ok(Box::new(SimSequence::open(dir, labels, rig)?));
    }
    if dir.join("depth.txt").is_file() {
        return Ok(Box::new(TumSequence::open(dir, None)?));
    }
    for d in [dir.to_path_buf(), dir.join("rgbd-frames")] {
        if SevenScenesSequence::looks_like(&d) {
            return Ok(Box::new(SevenScenesSequence::open(&d)?));
        }
    }
    Err(FusionError::NoFrames {
        path: dir.to_path_buf(),
        what: "frames.jsonl (simulator), depth.txt (TUM RGB-D) or frame-*.depth.png (7-Scenes)".into(),
    })
}
