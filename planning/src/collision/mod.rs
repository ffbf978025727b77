//! Collision geometry for planning: the arm's bodies on its chain frames, static obstacles from scenes,
//! signed distances with witness points (parry3d-f64), and distance rows for the diff-IK velocity dampers.

mod convert;
mod robot;
mod scene;
mod world;

pub use convert::{hull_shape, to_pose, trimesh_shape, urdf_shape};
pub use robot::{BodyFrame, RobotBody, RobotCollisionModel, MIN_FRAME_GAP};
pub use scene::{world_from_scene, ObstacleModel};
pub use world::{CollisionWorld, Obstacle, PairDistance, PairKind};

#[cfg(test)]
mod tests;
