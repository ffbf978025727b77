//! Simultaneous intrinsic and extrinsic calibration of the Kinect1 IR and RGB cameras from a ChArUco
//! target on the iiwa flange, as in SegICP-DSR: corners detected with sub-pixel refinement, predicted
//! through forward kinematics at the measured joint states, all parameters fitted at once.
//!
//! - [`target`]: the board ([`CharucoTarget`]) and its printed image.
//! - [`detect`]: corner detection (`calib-targets`) and image loading.
//! - [`problem`]: observations ([`CalibrationData`]), unknowns ([`CalibrationParams`]) and residuals.
//! - [`solver`]: the robust fit ([`fit`]) with Levenberg-Marquardt or L-BFGS-B.
//! - [`io`]: the TOML calibration file ([`CalibrationFile`]).
//! - [`overlay`]: the projected robot/target overlay image.

pub mod detect;
pub mod error;
pub mod io;
pub mod overlay;
pub mod problem;
pub mod solver;
pub mod target;

pub use detect::{load_gray, CornerDetector, CornerObservation, MIN_CORNERS_PER_VIEW};
pub use error::CalibrationError;
pub use io::{Calibration, CalibrationFile, PoseToml};
pub use overlay::{draw_overlay, OverlayInput};
pub use problem::{CalibrationData, CalibrationParams, CameraId, ReprojectionProblem, ViewObservation};
pub use solver::{fit, FitOptions, FitReport, Optimizer, ResidualStats};
pub use target::CharucoTarget;
