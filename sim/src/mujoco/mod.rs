//! MuJoCo as the second physics engine (feature `mujoco`): the same [`crate::physics::WorldSpec`] written
//! as MJCF, compiled by libmujoco 3.17 through `mujoco-rs`, stepped at the same rate under the same
//! controller and [`crate::physics::ControlPlan`], and scored by the same [`crate::scoring`] code through
//! [`crate::scoring::ScoredWorld`].
//!
//! What carries over from the rapier world: bodies, joint limits, armature, link masses and inertias,
//! exact gravity compensation (`gravcomp`), the convex pieces of every object (hulls as MuJoCo meshes),
//! object masses (uniform density over the pieces), friction coefficients, the collision filter, the arm
//! servo law and the force-limited gripper. What does not: MuJoCo combines two geoms' friction by the
//! maximum (rapier by the mean), has no restitution (contacts are critically damped), and its contacts are
//! soft with the shortest time constant it allows (2 dt).
//!
//! Build with `MUJOCO_DYNAMIC_LINK_DIR` pointing at the folder `tools/mujoco/install.sh` prints; run with it
//! on `LD_LIBRARY_PATH`.

pub mod bench;
pub mod error;
pub mod mjcf;
pub mod world;

pub use error::MujocoError;
pub use mjcf::{build_mjcf, Mjcf};
pub use world::MujocoWorld;
