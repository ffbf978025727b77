//! Collision worlds from scene instances: every placed object becomes an obstacle.

use nalgebra::Isometry3;
use scenes::{ObjectClass, SceneInstance};

use super::convert::{hull_shape, trimesh_shape};
use super::robot::RobotCollisionModel;
use super::world::CollisionWorld;
use crate::error::PlanningError;

/// How scene objects are represented as obstacles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObstacleModel {
    /// Convex hulls of every object: fast, conservative (fills the engine's concavities and the port).
    ConvexHulls,
    /// The engine as its exact triangle mesh (its fill port stays open, so a held funnel tip can enter it and
    /// fingers can reach around the cap), convex hulls for everything else. The default for task planning.
    ExactEngine,
}

/// A world holding `robot` (its chain base at `t_world_base`) and every object of `scene` except those named
/// in `skip` (e.g. an object held in the gripper, which is then a robot body instead).
///
/// # Errors
/// [`PlanningError::Shape`] if an object's mesh gives no usable shape.
pub fn world_from_scene(
    robot: RobotCollisionModel,
    t_world_base: Isometry3<f64>,
    scene: &SceneInstance,
    model: ObstacleModel,
    skip: &[&str],
) -> Result<CollisionWorld, PlanningError> {
    let mut world = CollisionWorld::new(robot, t_world_base);
    for obj in &scene.objects {
        if skip.contains(&obj.name.as_str()) {
            continue;
        }
        let shape = if model == ObstacleModel::ExactEngine && obj.class == ObjectClass::Engine {
            trimesh_shape(&obj.name, &obj.mesh)?
        } else {
            hull_shape(&obj.name, &obj.mesh)?
        };
        world.add_obstacle(&obj.name, &obj.t_world_object, shape);
    }
    Ok(world)
}
