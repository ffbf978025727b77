//! Physics: the robot and the scene objects in rapier3d (f64), joint servos tracking a [`ControlPlan`], a
//! force-limited 2F-85, contact-force bookkeeping and bitwise-reproducible snapshots.
//!
//! nalgebra f64 is used throughout; rapier's glam types appear only in [`convert`] and inside [`world`].

pub mod bench;
pub mod convert;
pub mod decompose;
pub mod error;
pub mod grasp;
pub mod objects;
pub mod params;
pub mod plan;
pub mod robot;
pub mod setup;
pub mod shapes;
pub mod world;

pub use error::PhysicsError;
pub use objects::ObjectSpec;
pub use params::{ArmServo, PhysicsParams, RobotModel};
pub use plan::{ControlPlan, GripperAction, GripperEvent, JointKnot, JointPath};
pub use robot::{BodyRole, RobotSpec};
pub use shapes::{ConvexGeometry, ConvexPiece};
pub use world::{PhysicsWorld, WorldSnapshot, WorldSpec};
