//! The `dsr` subcommands, one module each.

pub mod bench;
pub mod calibrate;
pub mod dataset;
pub mod demo;
pub mod estimate;
pub mod fuse;
pub mod merge;
pub mod render;
pub mod segment;
pub mod validate;
