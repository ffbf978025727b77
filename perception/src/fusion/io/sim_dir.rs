//! The simulator's frame directories (`dsr render`), read through `robots::sensor::FrameDirReader`.

use std::path::Path;

use nalgebra::Isometry3;
use robots::models::{names, SystemModel};
use robots::sensor::{FrameDirReader, JointState};
use robots::Kinect1Rig;

use super::{Sequence, SequenceFrame};
use crate::fusion::error::FusionError;
use crate::fusion::pipeline::SensorSetup;

/// Which Kinect model registers labels and colour onto the depth pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RigChoice {
    /// The nominal device (`Kinect1Rig::nominal`): what a robot has before calibration.
    Nominal,
    /// The true device recorded with the frames: an oracle, to be reported as such.
    Truth,
}

/// A simulator frame directory as a fusion sequence. Depth is in millimetres in the IR camera; labels, when
/// asked for, are the true RGB-camera label images (an oracle standing in for the segmenter); the reference
/// pose is the true `T_world_ir`; the prior is the head's forward kinematics from the recorded joints
/// (robot base at the world origin).
#[derive(Debug)]
pub struct SimSequence {
    reader: FrameDirReader,
    labels: bool,
    rig: Kinect1Rig,
    system: SystemModel,
}

impl SimSequence {
    /// Opens `dir`.
    ///
    /// # Errors
    /// The reader's errors; [`FusionError::NoFrames`] for an empty directory.
    pub fn open(dir: &Path, labels: bool, rig: RigChoice) -> Result<Self, FusionError> {
        let reader = FrameDirReader::open(dir)?;
        let first = reader.records().first().ok_or_else(|| FusionError::NoFrames {
            path: dir.to_path_buf(),
            what: "records in frames.jsonl".into(),
        })?;
        let rig = match rig {
            RigChoice::Nominal => Kinect1Rig::nominal(),
            RigChoice::Truth => {
                let pose =
                    |p: &robots::sensor::PoseRecord| p.to_isometry().unwrap_or_else(Isometry3::identity);
                Kinect1Rig {
                    ir: first.ir,
                    rgb: first.rgb,
                    t_ir_rgb: pose(&first.t_ir_rgb),
                    t_ir_projector: pose(&first.t_ir_projector),
                    min_range_m: first.min_range_m,
                    max_range_m: first.max_range_m,
                }
            }
        };
        Ok(Self { reader, labels, rig, system: robots::models::system() })
    }
}

/// `T_world_ir` from head forward kinematics, the robot's torso base at the world origin; `None` when the
/// joint state lacks the head joints.
pub fn head_prior(system: &SystemModel, joints: &JointState) -> Option<Isometry3<f64>> {
    let tree = &system.tree;
    let mut q = tree.zero_q();
    for (name, &value) in joints.names.iter().zip(&joints.positions) {
        if let Some(i) = tree.q_index(name) {
            q[i] = value;
        }
    }
    joints.position(names::JOINT_HEAD_PAN)?;
    joints.position(names::JOINT_HEAD_TILT)?;
    let link = tree.link_id(names::KINECT_IR)?;
    Some(tree.link_pose(&q, link))
}

impl Sequence for SimSequence {
    fn describe(&self) -> String {
        format!("simulator frame directory {}", self.reader.dir().display())
    }

    fn len(&self) -> usize {
        self.reader.len()
    }

    fn setup(&self) -> SensorSetup {
        SensorSetup::kinect(&self.rig)
    }

    fn read(&self, i: usize) -> Result<SequenceFrame, FusionError> {
        let (frame, truth) = if self.labels {
            let (f, t) = self.reader.read(i)?;
            (f, Some(t))
        } else {
            (self.reader.read_frame(i)?, None)
        };
        let record = &self.reader.records()[i];
        Ok(SequenceFrame {
            index: frame.index,
            time_s: frame.time_s,
            t_world_camera_truth: record.t_world_ir.to_isometry(),
            t_world_prior: head_prior(&self.system, &frame.joints),
            joints: Some(frame.joints),
            depth: frame.depth_mm,
            depth_scale_m: 0.001,
            rgb: Some(frame.rgb),
            labels: truth.map(|t| t.labels_rgb),
        })
    }
}
