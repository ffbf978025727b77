//! The `dsr` subcommands, one module each.

pub mod bench;
pub mod calibrate;
pub mod dataset;
pub mod demo;
pub mod estimate;
pub mod exp1;
pub mod exp2;
pub mod exp3;
pub mod fuse;
pub mod merge;
pub mod render;
pub mod segment;
pub mod trial;
pub mod validate;
