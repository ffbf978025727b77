//! The Kinect1 simulator: renders the IR, RGB and projector views of a [`RenderScene`](crate::render::RenderScene)
//! and turns them into a sensor frame with the structured-light noise model of [`noise`].

mod capture;
pub mod noise;

pub use capture::{CaptureViews, Kinect1Sim};
pub use noise::{expected_sigma_z, NoiseParams};
