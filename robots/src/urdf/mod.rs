//! URDF loading: urdf-rs parses the XML, this module validates it and builds a [`crate::KinematicTree`].
//!
//! Supported: `fixed`, `revolute`, `continuous` (a revolute joint with infinite limits) and `prismatic`
//! joints, `<mimic>`, box/cylinder/sphere/mesh geometry and urdf-rs's `<capsule radius length>` extension
//! (a cylinder of `length` along z capped by hemispheres), colours inline or by named `<material>`.

mod parse;
