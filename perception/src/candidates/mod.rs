//! Model candidates: the surface of a CAD mesh visible from a grid of viewing directions, found with perception's
//! own z-buffer rasteriser (one exact ray-plane hit per pixel), with normals, cached per object and view.

mod error;
mod raster;
mod sample;
mod set;
mod view;

pub use error::CandidateError;
pub use raster::{render_visible, PreparedMesh, ViewCamera, VisibleSurface};
pub use sample::sample_surface;
pub use set::{Candidate, CandidateParams, CandidateSet};
pub use view::{look_at_rotation, ViewDirection};
