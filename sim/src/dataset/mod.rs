//! Randomised oil-change scenes rendered into a segmentation dataset (RGB images + class-id label images),
//! for training the segmentation network and scoring it on held-out scenes.
//!
//! Every sample is one freshly drawn scene: the engine (cap seated or lying on the table), the funnel, the oil
//! bottle, clutter (labelled background), the table on a floor with a wall behind, the robot (torso, iiwa14 and
//! 2F-85, class robot) in a random arm pose, random object colours and textures, random lights and a random
//! head pose; the Kinect1 RGB camera is a seeded perturbation of the nominal device and its image gets the
//! simulator's exposure and pixel noise ([`crate::kinect::Kinect1Sim`]). The 640x480 Kinect image is then
//! reduced to the dataset size by an integer box filter (RGB: mean, labels: majority), the same reduction the
//! segmenter applies to a 640x480 frame before inference.
//!
//! Held-out samples come from a different scene family ([`SceneFamily::HeldOut`]): clutter kinds never used
//! in training (screwdrivers and hammers), denser clutter and layouts with the funnel and the bottle clustered
//! next to the engine.

mod appearance;
mod downsample;
mod layout;
mod sample;
mod writer;

pub use downsample::{box_mean_rgb, majority_labels, DownsampleError};
pub use layout::{random_scene, SceneFamily};
pub use sample::{render_sample, Sample, SampleError, SampleSpec};
pub use writer::{write_dataset, DatasetConfig, DatasetError, DatasetSummary, Split, DATASET_JSON};
