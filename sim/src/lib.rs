//! Simulation: the Kinect1 renderer and its noise model, physics and trial scoring.
//!
//! - [`render`]: a CPU rasteriser of meshes placed in the world (depth, normals, labels, shaded colour).
//! - `gpu` (feature `gpu`): the same views rendered with wgpu.
//! - `mujoco` (feature `mujoco`): the physics world in MuJoCo, scored by the same code.
//! - [`kinect`]: the Kinect1 simulator (IR depth with the structured-light noise model, RGB, ground truth).

pub mod calib_target;
pub mod dataset;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod kinect;
#[cfg(feature = "mujoco")]
pub mod mujoco;
pub mod physics;
pub mod render;
pub mod scoring;
