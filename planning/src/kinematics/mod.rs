//! Fast serial-chain kinematics for the arm (forward kinematics and Jacobians on preallocated buffers),
//! extracted from a robot's kinematic tree or built from explicit joints.

mod chain;
mod from_tree;
mod reference;

pub use chain::{ChainJoint, ChainJointKind, SerialChain};
pub use reference::iiwa14_reference_chain;
