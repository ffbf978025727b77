//! Sensor frames (what a real robot + Kinect give) and their ground truth (simulation only).

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::kinect::Kinect1Rig;

/// A 16-bit depth image: millimetres along the optical axis, 0 = invalid.
pub type DepthImage = image::ImageBuffer<image::Luma<u16>, Vec<u16>>;
/// A 16-bit instance-id image (0 = background).
pub type InstanceImage = image::ImageBuffer<image::Luma<u16>, Vec<u16>>;

/// Joint positions by name (rad or m), as a robot driver publishes them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Joint names.
    pub names: Vec<String>,
    /// Positions (rad or m), one per name.
    pub positions: Vec<f64>,
}

impl JointState {
    /// Position of a joint by name.
    pub fn position(&self, name: &str) -> Option<f64> {
        self.names.iter().position(|n| n == name).map(|i| self.positions[i])
    }
}

/// One Kinect frame with the robot's joint state: everything perception may use (no ground truth).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Frame number in the sequence.
    pub index: u64,
    /// Capture time (s) from the start of the sequence.
    pub time_s: f64,
    /// RGB camera image, lens distortion included.
    pub rgb: image::RgbImage,
    /// Depth in the IR camera (mm, 0 = invalid).
    pub depth_mm: DepthImage,
    /// Robot joint state at capture.
    pub joints: JointState,
}

/// True pose and identity of one scene object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectTruth {
    /// Object name from the scene.
    pub name: String,
    /// Semantic class id (`scenes::ObjectClass::id`).
    pub class_id: u8,
    /// Instance id, as in [`FrameTruth::instances_rgb`].
    pub instance_id: u16,
    /// `T_world_object`.
    pub t_world_object: Isometry3<f64>,
}

/// Ground truth of a frame: read only by scoring and oracle modes.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTruth {
    /// Class id per pixel of the RGB camera.
    pub labels_rgb: image::GrayImage,
    /// Class id per pixel of the IR camera.
    pub labels_ir: image::GrayImage,
    /// Instance id per pixel of the RGB camera.
    pub instances_rgb: InstanceImage,
    /// The true device (intrinsics, distortion, extrinsics).
    pub rig: Kinect1Rig,
    /// `T_world_ir`: the IR optical frame in the world.
    pub t_world_ir: Isometry3<f64>,
    /// `T_world_rgb`: the RGB optical frame in the world.
    pub t_world_rgb: Isometry3<f64>,
    /// Every scene object.
    pub objects: Vec<ObjectTruth>,
}
