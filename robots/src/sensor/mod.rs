//! What the robot and its Kinect give perception, the ground truth kept beside it for scoring, and the frame
//! directory format both are stored in.
//!
//! A frame directory holds, per frame `N` (6 digits), `frame_N_rgb.png` (8-bit RGB, RGB camera, distorted),
//! `frame_N_depth.png` (16-bit grey, IR camera, millimetres, 0 = invalid), `frame_N_label.png` (8-bit class
//! ids in the RGB camera), `frame_N_label_ir.png` (class ids in the IR camera), `frame_N_instance.png`
//! (16-bit instance ids in the RGB camera), and one line per frame in `frames.jsonl` ([`FrameRecord`]).

mod error;
mod frame;
mod frame_dir;
mod record;

pub use error::FrameDirError;
pub use frame::{DepthImage, Frame, FrameTruth, InstanceImage, JointState, ObjectTruth};
pub use frame_dir::{FrameDirReader, FrameDirWriter, FRAMES_JSONL};
pub use record::{FrameRecord, ObjectRecord, PoseRecord};
