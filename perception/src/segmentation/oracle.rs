//! The oracle: the simulator's true labels, for experiments that isolate the rest of the pipeline.

use image::GrayImage;
use robots::sensor::{Frame, FrameTruth};

use super::{SegmentationError, Segmenter};

/// Returns `truth.labels_rgb` unchanged. Never a perception result: [`Segmenter::is_oracle`] is true and the
/// name says "oracle (ground truth)", so reports can flag it.
#[derive(Clone, Copy, Debug, Default)]
pub struct OracleSegmenter;

impl Segmenter for OracleSegmenter {
    fn name(&self) -> String {
        "oracle (ground truth labels from the simulator)".to_string()
    }

    fn is_oracle(&self) -> bool {
        true
    }

    fn segment(&mut self, frame: &Frame, truth: Option<&FrameTruth>) -> Result<GrayImage, SegmentationError> {
        let truth = truth.ok_or(SegmentationError::NoTruth)?;
        let labels = &truth.labels_rgb;
        if labels.dimensions() != frame.rgb.dimensions() {
            return Err(SegmentationError::ImageSize {
                width: frame.rgb.width(),
                height: frame.rgb.height(),
                in_w: labels.width(),
                in_h: labels.height(),
            });
        }
        Ok(labels.clone())
    }
}
