//! Hardware as data and math: URDF robot models, kinematics, camera models, the Kinect1 rig and its frames.
//!
//! - [`KinematicTree`]: links, joints and geometry loaded from URDF ([`urdf`]), forward kinematics and
//!   geometric Jacobians ([`kinematics`]).
//! - [`models`]: the embedded iiwa14, Robotiq 2F-85 and torso/pan-tilt head, and the assembled [`SystemModel`].
//! - [`camera`]: pinhole + Brown-Conrady cameras; [`kinect`]: the Kinect1 rig (nominal and seeded "true"
//!   devices); [`kinect_device`]: the rig with its head mounting ([`Kinect1Device`], nominal and the seeded
//!   true device the simulator renders with).
//! - [`sensor`]: what the robot and Kinect give perception ([`sensor::Frame`]), ground truth for scoring
//!   ([`sensor::FrameTruth`]) and the frame directory format.

#![warn(missing_docs)]

pub mod camera;
pub mod error;
pub mod kinect;
pub mod kinect_device;
pub mod kinematics;
pub mod models;
pub mod sensor;
pub mod urdf;

pub use camera::{CameraModel, Distortion, Intrinsics};
pub use error::RobotError;
pub use kinect::Kinect1Rig;
pub use kinect_device::Kinect1Device;
pub use kinematics::{
    Inertial, Joint, JointKind, JointLimits, KinematicTree, Link, LinkGeometry, LinkId, Mimic, Shape,
};
pub use models::SystemModel;
