//! The calibration scene: a printed target plate on the iiwa flange, the "true" (perturbed) Kinect mounting
//! and target mount, an automatic set of arm/head poses, and RGB + IR images of the target rendered with
//! the true device.
//!
//! - [`truth`]: the true device ([`CalibTruth`]): perturbed rig, head-to-camera mounting, target mount.
//! - [`board`]: the target plate as a render item with a printed image ([`TargetBoard`]).
//! - [`poses`]: the automatic pose set ([`plan_pose_set`]).
//! - [`capture`]: rendering one pose's RGB and IR images with encoder noise ([`capture`]).
//!
//! The robot's own links are not drawn in these images (only the plate, which faces the camera with the
//! arm behind it); the perception overlay draws the kinematic skeleton instead.

pub mod board;
pub mod capture;
pub mod poses;
pub mod truth;

pub use board::TargetBoard;
pub use capture::{capture, CalibCapture, CaptureOptions};
pub use poses::{plan_pose_set, CalibPose, PoseSetOptions};
pub use truth::{CalibTruth, MOUNT_MAX_ROTATION_RAD, MOUNT_MAX_TRANSLATION_M};

/// Errors of the calibration scene.
#[derive(Debug, thiserror::Error)]
pub enum CalibSceneError {
    /// The robot model lacks a link the scene needs.
    #[error("robot model: {0}")]
    Model(String),
    /// The pose planner could not find enough poses.
    #[error("pose set: {0}")]
    Poses(String),
    /// Bad input (an empty target image, a non-positive size).
    #[error("calibration scene input: {0}")]
    Input(String),
}
