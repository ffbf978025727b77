//! Hardware as data and math: URDF robot models, kinematics, camera models, the Kinect1 rig and its frames.

pub mod camera;

pub use camera::{CameraModel, Distortion, Intrinsics};
