//! Perception: calibration, segmentation, dense semantic fusion, cropping, ray-cast candidates, ICP, pose selection.

pub mod calibration;
pub mod candidates;
pub mod cloud;
pub mod fusion;
pub mod icp;
pub mod registration;
pub mod segmentation;

#[cfg(test)]
mod test_shapes;
