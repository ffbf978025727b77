//! Scene files (TOML): the format's raw schema, validation into a [`Scene`] with errors that name the file,
//! line and field, seeded instantiation into a [`SceneInstance`], and the builtin scenes.
//! The format is documented in `scenes/README.md`.

mod builtin;
mod error;
mod footprint;
mod instantiate;
mod load;
mod model;
mod schema;
mod trajectory;

pub use builtin::{builtin, builtin_names};
pub use error::SceneError;
pub use footprint::Footprint;
pub use instantiate::{PlacedObject, SceneInstance, PLACEMENT_MARGIN_M};
pub use load::{DEFAULT_PLACEMENT_TRIES, HEAD_PAN_LIMIT_RAD, HEAD_TILT_LIMITS_RAD, IIWA_JOINT_LIMITS_RAD};
pub use model::{ClutterSpec, Light, ObjectSpec, Placement, RandomRegion, RobotPlacement, Scene, Spot};
pub use trajectory::CameraTrajectory;
