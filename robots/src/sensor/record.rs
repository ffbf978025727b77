//! The JSON records of `frames.jsonl`.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use super::frame::JointState;
use crate::camera::CameraModel;

/// A pose as JSON: `{"translation":[x,y,z],"quaternion_xyzw":[x,y,z,w]}` (metres; unit quaternion).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseRecord {
    /// Translation (m).
    pub translation: [f64; 3],
    /// Rotation as a unit quaternion, scalar last.
    pub quaternion_xyzw: [f64; 4],
}

impl PoseRecord {
    /// Largest accepted deviation of the quaternion norm from 1.
    pub const UNIT_TOLERANCE: f64 = 1e-6;

    /// The isometry, normalising the quaternion; `None` if it is not finite or its norm is off by more
    /// than [`PoseRecord::UNIT_TOLERANCE`].
    pub fn to_isometry(&self) -> Option<Isometry3<f64>> {
        let [x, y, z, w] = self.quaternion_xyzw;
        let q = Quaternion::new(w, x, y, z);
        let n = q.norm();
        if !n.is_finite()
            || (n - 1.0).abs() > Self::UNIT_TOLERANCE
            || self.translation.iter().any(|v| !v.is_finite())
        {
            return None;
        }
        // Keep the stored values bit for bit when they are already unit (exact JSON round trips).
        let rotation =
            if n == 1.0 { UnitQuaternion::new_unchecked(q) } else { UnitQuaternion::from_quaternion(q) };
        let [tx, ty, tz] = self.translation;
        Some(Isometry3::from_parts(Translation3::new(tx, ty, tz), rotation))
    }
}

impl From<&Isometry3<f64>> for PoseRecord {
    fn from(t: &Isometry3<f64>) -> Self {
        let q = t.rotation.quaternion();
        let v = t.translation.vector;
        Self { translation: [v.x, v.y, v.z], quaternion_xyzw: [q.i, q.j, q.k, q.w] }
    }
}

impl From<Isometry3<f64>> for PoseRecord {
    fn from(t: Isometry3<f64>) -> Self {
        Self::from(&t)
    }
}

/// One object's identity and true pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectRecord {
    /// Object name.
    pub name: String,
    /// Semantic class id.
    pub class_id: u8,
    /// Instance id.
    pub instance_id: u16,
    /// `T_world_object`.
    pub t_world_object: PoseRecord,
}

/// One line of `frames.jsonl`: file names (relative to the directory), the true cameras and poses, the joint
/// state and the objects.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// Frame number.
    pub index: u64,
    /// Capture time (s).
    pub time_s: f64,
    /// RGB image file.
    pub rgb_file: String,
    /// Depth image file (16-bit, mm).
    pub depth_file: String,
    /// RGB-camera label file (8-bit class ids).
    pub label_file: String,
    /// IR-camera label file (8-bit class ids).
    pub label_ir_file: String,
    /// RGB-camera instance file (16-bit).
    pub instance_file: String,
    /// True IR camera (intrinsics and distortion).
    pub ir: CameraModel,
    /// True RGB camera.
    pub rgb: CameraModel,
    /// `T_world_ir`.
    pub t_world_ir: PoseRecord,
    /// `T_world_rgb`.
    pub t_world_rgb: PoseRecord,
    /// True `T_ir_rgb`.
    pub t_ir_rgb: PoseRecord,
    /// True `T_ir_projector`.
    pub t_ir_projector: PoseRecord,
    /// Closest valid depth (m).
    pub min_range_m: f64,
    /// Farthest valid depth (m).
    pub max_range_m: f64,
    /// Joint state at capture.
    pub joints: JointState,
    /// Every object's true pose.
    pub objects: Vec<ObjectRecord>,
}
