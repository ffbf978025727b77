//! Objects (procedural CAD meshes), scene files (TOML) and their loading.

pub mod class;
pub mod mesh;

pub use class::ObjectClass;
pub use mesh::TriMesh;
