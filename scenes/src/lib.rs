//! Objects (procedural CAD meshes), scene files (TOML) and their loading.
//!
//! - [`mesh`]: [`TriMesh`] and its checks, sampling, ray casts and PLY/OBJ files.
//! - [`primitives`]: watertight boxes, cylinders, spheres, capsules, frusta, lathes and extrusions.
//! - [`objects`]: the task objects (engine with its oil fill port, cap, funnel, oil bottle, table) and
//!   clutter, each in its own frame with named frames, and [`ObjectKind`] tying them to scene files.
//! - [`appearance`]: procedural albedo textures.
//! - [`scene`]: scene files (TOML), validation with file/line/field errors, and seeded instantiation.

#![warn(missing_docs)]

pub mod appearance;
pub mod class;
pub mod mesh;
pub mod objects;
pub mod primitives;
pub mod scene;

pub use appearance::Texture;
pub use class::ObjectClass;
pub use mesh::{MeshError, PlyFormat, RayHit, TriMesh};
pub use objects::{EngineModel, ObjectKind, PhysicalProperties};
pub use scene::{
    builtin, builtin_names, CameraTrajectory, Light, PlacedObject, RobotPlacement, Scene, SceneError,
    SceneInstance,
};
