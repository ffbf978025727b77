//! Kinematic trees: the model (links, joints, geometry), forward kinematics and geometric Jacobians.

mod fk;
mod jacobian;
mod tree;

pub use tree::{
    Inertial, Joint, JointKind, JointLimits, KinematicTree, Link, LinkGeometry, LinkId, Mimic, Shape,
};
