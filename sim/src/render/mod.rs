//! A CPU rasteriser: depth, normals, labels and Lambert-shaded colour of a [`RenderScene`] from any
//! [`robots::CameraModel`], lens distortion applied exactly. Tiles are rasterised in parallel with rayon.

pub mod bench_scenes;
pub(crate) mod fastmath;
mod instance;
mod layout;
mod raster;
mod robot;
mod scene;
mod view;

pub use instance::ROOM_RGB;
pub use layout::SampleLayout;
pub use robot::{RobotGeometry, RobotPart};
pub use scene::{is_closed, DirectionalLight, ItemTexture, RenderItem, RenderScene};
pub use view::{render_view, render_view_with_layout, LayoutCache, RenderOptions, ViewBuffers, NO_ITEM};
