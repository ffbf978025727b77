//! A CPU rasteriser: depth, normals, labels and Lambert-shaded colour of a [`RenderScene`] from any
//! [`robots::CameraModel`], lens distortion applied exactly. Tiles are rasterised in parallel with rayon.

pub mod bench_scenes;
mod layout;
mod raster;
mod scene;
mod view;

pub use layout::SampleLayout;
pub use scene::{is_closed, DirectionalLight, ItemTexture, RenderItem, RenderScene};
pub use view::{render_view, render_view_with_layout, LayoutCache, RenderOptions, ViewBuffers, NO_ITEM};
