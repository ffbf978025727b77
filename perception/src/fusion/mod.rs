//! Dense semantic fusion: an ElasticFusion-style surfel map, tracked frame-to-model with point-to-plane ICP
//! plus the SegICP-DSR label term, on the CPU.
//!
//! Per frame ([`Fusion::process`]): depth to metres and a 13x13 bilateral filter ([`filter`]); labels and
//! colour registered from the RGB camera onto the IR (depth) pixels through the rig extrinsic
//! ([`register`]); vertex, normal and intensity maps in a 3-level pyramid ([`pyramid`]); tracking against
//! the map's predicted view with ICP + label (or grey) terms in one 6x6 Gauss-Newton system ([`tracking`]);
//! confidence-weighted fusion into surfels with a label histogram each, new surfels where nothing matches
//! and removal of surfels that stay unstable ([`map`], [`surfel`]); the next predicted view ([`predict`]).
//!
//! Frames: the tracked pose is `T_world_camera` of the depth camera; surfels live in the world frame (the
//! frame of the first pose given). Units: metres, radians, seconds.
//!
//! Inputs and outputs are in [`io`] (simulator frame directories, TUM RGB-D, 7-Scenes; PLY and TUM
//! trajectories); [`eval`] scores trajectories and fused clouds; [`bench`] times the pipeline.

pub mod bench;
pub mod camera;
pub mod error;
pub mod eval;
pub mod filter;
pub mod io;
pub mod map;
mod math;
pub mod params;
pub mod pipeline;
pub mod predict;
pub mod pyramid;
pub mod register;
pub mod simd;
pub mod surfel;
pub mod synthetic;
pub mod tracking;

pub use error::FusionError;
pub use map::SurfelMap;
pub use params::{FusionParams, InitMode, TrackingMode};
pub use pipeline::{FrameInput, FrameReport, Fusion, SensorSetup, StageTimes};
pub use surfel::{Surfel, MAX_LABELS, NO_LABEL};
pub use tracking::TrackingStats;
