//! The end-to-end wiring used by `dsr demo` and the experiments: a simulated session (scene, robot, Kinect1),
//! perception (SegICP on single frames and SegICP-DSR on the fused map) and result records.
//!
//! Every stage that is not the real one says so: `LabelSource::Oracle` (true label images) and
//! `CalibrationSource::Oracle` (the simulator's true device) are reported in every record they touch.

pub mod calibration;
pub mod capture;
pub mod estimate;
pub mod records;
pub mod sweep;
pub mod trial;
