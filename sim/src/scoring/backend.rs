//! What the scoring code needs from a physics engine, so that rapier and MuJoCo trials are scored by the
//! same code: poses by name, the contacts of the last step between named owners, and the clock.

use nalgebra::Isometry3;

use crate::physics::world::{ContactNow, Owner};
use crate::physics::{PhysicsError, PhysicsWorld};

/// A physics world the trial scoring can watch and step.
///
/// Owners are the named holders of collision geometry (robot links, objects, the floor); contacts are
/// reported between owners with the total normal force of the last step.
pub trait ScoredWorld {
    /// Current pose of a scene object (`T_world_object`).
    fn object_pose(&self, name: &str) -> Result<Isometry3<f64>, PhysicsError>;
    /// Current pose of a URDF link of the robot (`T_world_link`).
    fn link_pose(&self, link: &str) -> Result<Isometry3<f64>, PhysicsError>;
    /// The owners of collision geometry; contacts refer to them by index.
    fn owners(&self) -> &[Owner];
    /// Index of the owner with this name (link, object or "floor").
    fn owner_index(&self, name: &str) -> Option<usize>;
    /// Contacts between owners in the last step (total normal force, N).
    fn contacts_now(&self) -> &[ContactNow];
    /// Total normal force between two owners in the last step (N); 0 when not touching.
    fn contact_force_now(&self, a: usize, b: usize) -> f64;
    /// Is this robot body (index in the robot spec) a finger?
    fn is_finger_body(&self, body: usize) -> bool;
    /// Simulated time (s).
    fn time_s(&self) -> f64;
    /// Step length (s).
    fn dt(&self) -> f64;
    /// End of the installed control plan in world time (s).
    fn plan_end_s(&self) -> f64;
    /// Advances one step under the controller.
    fn step(&mut self);
}

impl ScoredWorld for PhysicsWorld {
    fn object_pose(&self, name: &str) -> Result<Isometry3<f64>, PhysicsError> {
        PhysicsWorld::object_pose(self, name)
    }
    fn link_pose(&self, link: &str) -> Result<Isometry3<f64>, PhysicsError> {
        PhysicsWorld::link_pose(self, link)
    }
    fn owners(&self) -> &[Owner] {
        PhysicsWorld::owners(self)
    }
    fn owner_index(&self, name: &str) -> Option<usize> {
        PhysicsWorld::owner_index(self, name)
    }
    fn contacts_now(&self) -> &[ContactNow] {
        PhysicsWorld::contacts_now(self)
    }
    fn contact_force_now(&self, a: usize, b: usize) -> f64 {
        PhysicsWorld::contact_force_now(self, a, b)
    }
    fn is_finger_body(&self, body: usize) -> bool {
        PhysicsWorld::is_finger_body(self, body)
    }
    fn time_s(&self) -> f64 {
        PhysicsWorld::time_s(self)
    }
    fn dt(&self) -> f64 {
        self.params().dt
    }
    fn plan_end_s(&self) -> f64 {
        PhysicsWorld::plan_end_s(self)
    }
    fn step(&mut self) {
        PhysicsWorld::step(self)
    }
}
