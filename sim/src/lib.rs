//! Simulation: the Kinect1 renderer and its noise model, physics and trial scoring.
//!
//! - [`render`]: a CPU rasteriser of meshes placed in the world (depth, normals, labels, shaded colour).

pub mod render;
pub mod physics;
