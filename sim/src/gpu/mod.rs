//! The GPU renderer (feature `gpu`): the CPU renderer's outputs ([`crate::render::ViewBuffers`]: depth,
//! normals, labels, instance ids, shaded colour) from a wgpu rasteriser on any Vulkan, Metal, DX12 or GL
//! adapter, including software ones (lavapipe).
//!
//! Lens distortion is matched exactly rather than by resampling: triangles are rasterised undistorted into a
//! triangle-index texture, and a compute pass intersects each output pixel's own ray (the camera model's
//! undistorted pixel centre, as in the CPU renderer) with the triangles found around it. Depth comes from
//! that ray-plane intersection in f32. Labels, shading and textures are filled in on the CPU after
//! readback, and Kinect captures apply the CPU noise model to the GPU renders ([`GpuRenderer::capture`]).

mod device;
mod error;
mod geometry;
mod kinect;
mod renderer;

pub use error::GpuError;
pub use renderer::{GpuOptions, GpuRenderer, ViewRequest};
