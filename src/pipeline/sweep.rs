//! One look at the scene, frame by frame, as the robot runs it: capture a Kinect1 frame with the head at the
//! next pose, label it (CNN or oracle), register every tracked object in that frame alone (SegICP), fuse the
//! frame into the dense semantic map and register again on the map fused so far (SegICP-DSR).
//!
//! `dsr demo` and the experiments run the same loop; a [`Sweep`] is one independent look (a fresh map and fresh
//! pruning priors), so an experiment that needs independent estimates starts a new one.

use std::time::Instant;

use anyhow::Context;
use image::GrayImage;
use nalgebra::{Isometry3, Point3};
use perception::cloud::PointCloud;
use perception::fusion::io::{map_to_cloud, REGISTRATION_MIN_CONFIDENCE};
use perception::fusion::{FrameInput, Fusion, FusionParams, InitMode, SensorSetup, TrackingMode};
use perception::segmentation::{Backend, CnnSegmenter};
use robots::sensor::{Frame, FrameTruth};
use serde::{Deserialize, Serialize};

use super::capture::SimSession;
use super::estimate::{ObjectEstimate, Perceiver};

/// Wall time of each stage of one frame, milliseconds.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct StageTimes {
    /// Rendering the Kinect1 frame (depth, RGB, noise): the simulator's cost, not the robot's.
    pub render_ms: f64,
    /// Segmentation (CNN forward pass; ~0 for oracle labels).
    pub segment_ms: f64,
    /// Depth to points + SegICP on the frame, all tracked objects.
    pub single_ms: f64,
    /// Fusing the frame into the surfel map.
    pub fuse_ms: f64,
    /// Map to labelled cloud + SegICP on it, all tracked objects.
    pub fused_ms: f64,
}

/// What one frame of a look produced.
pub struct SweepFrame {
    /// The frame (what the robot's sensors published).
    pub frame: Frame,
    /// The simulator's truth for the frame (scoring only).
    pub truth: FrameTruth,
    /// The CNN's labels, when the CNN ran (otherwise the truth's label image was used, an oracle).
    pub cnn_labels: Option<GrayImage>,
    /// SegICP on this frame alone, one estimate per [`Perceiver::models`] entry.
    pub single: Vec<ObjectEstimate>,
    /// SegICP on the map fused up to and including this frame, same order.
    pub fused: Vec<ObjectEstimate>,
    /// Surfels in the map after this frame.
    pub surfels: usize,
    /// Stage timings.
    pub times: StageTimes,
}

/// What [`Sweep::fuse_and_register`] did with one frame.
pub struct DsrStep {
    /// SegICP-DSR estimates on the map fused up to and including the frame, one per [`Perceiver::models`]
    /// entry.
    pub fused: Vec<ObjectEstimate>,
    /// Surfels in the map after the frame.
    pub surfels: usize,
    /// Fusing the frame, ms.
    pub fuse_ms: f64,
    /// The map's tracked-object cloud, ms.
    pub extract_ms: f64,
    /// SegICP on that cloud, all tracked objects, ms.
    pub register_ms: f64,
}

/// The fusion settings of a head sweep: point-to-plane ICP tracking started from the head kinematics' absolute
/// camera pose (the robot's joint state through the calibrated mounting), and a confidence threshold of 4
/// observations instead of ElasticFusion's 10, because a sweep of tens of frames sees each object in fewer
/// frames than a 30 Hz stream would.
///
/// Chosen by measurement (`dsr exp1 --scenes 3 --frames 50`, CNN labels, calibrated camera, 388 scored
/// object-frames, SegICP-DSR success / mean translation error over successes): ICP + label term from the
/// kinematic motion (ElasticFusion's odometry chaining) 93.3 % / 8.4 mm; ICP + label from the absolute prior
/// 92.3 % / 8.1 mm; ICP alone from the absolute prior 93.8 % / 1.1 mm; no tracking (kinematics only)
/// 93.8 % / 0.9 mm. Those label-term runs had the label term outweighing ICP 25x (label intensity scale 1.0),
/// which aligned the CNN's label edges, drawn a few pixels off the geometry, at the cost of the surfaces.
/// With the scale at 0.1 (`71194e3`) the label term is on par: ICP + label from the absolute prior 97.4 % /
/// 1.31 mm (σ 0.97) against ICP alone 97.9 % / 1.27 mm (σ 2.28), the same run otherwise (`--fusion-params`
/// with `mode = "IcpLabel"`). ICP alone stays the default here: as accurate on these scenes and a few
/// milliseconds per frame cheaper (no label pyramids or image term). ICP still corrects the kinematic pose
/// each frame.
pub fn sweep_fusion_params() -> FusionParams {
    FusionParams {
        mode: TrackingMode::Icp,
        init: InitMode::PriorAbsolute,
        confidence_threshold: 4.0,
        ..FusionParams::default()
    }
}

/// One independent look: its own surfel map and its own pruning priors (the previous frame's estimates).
pub struct Sweep {
    fusion: Fusion,
    params: FusionParams,
    previous_single: Vec<Option<Isometry3<f64>>>,
    previous_fused: Vec<Option<Isometry3<f64>>>,
    frames: usize,
    last_t_world_camera: Option<Isometry3<f64>>,
}

impl Sweep {
    /// A new look for `perceiver` (its believed camera sets the fusion's sensor model).
    pub fn new(perceiver: &Perceiver, params: FusionParams) -> anyhow::Result<Self> {
        let fusion = Fusion::new(&SensorSetup::kinect(&perceiver.rig), params.clone())
            .context("creating the fusion")?;
        let n = perceiver.models.len();
        Ok(Self {
            fusion,
            params,
            previous_single: vec![None; n],
            previous_fused: vec![None; n],
            frames: 0,
            last_t_world_camera: None,
        })
    }

    /// The latest SegICP estimates (world frame), one per model; `None` where the last frame found none.
    pub fn last_single(&self) -> &[Option<Isometry3<f64>>] {
        &self.previous_single
    }

    /// The latest SegICP-DSR estimates (world frame), one per model.
    pub fn last_fused(&self) -> &[Option<Isometry3<f64>>] {
        &self.previous_fused
    }

    /// Surfels in the map now.
    pub fn surfels(&self) -> usize {
        self.fusion.map().surfels().len()
    }

    /// The fused labelled map as a world-frame cloud (surfels at or above the confidence threshold, seen from
    /// the last tracked camera pose); empty before the first frame.
    pub fn map_cloud(&self) -> PointCloud {
        let origin = self.last_t_world_camera.map_or(Point3::origin(), |t| t * Point3::origin());
        map_to_cloud(self.fusion.map(), self.params.confidence_threshold, None, origin)
    }

    /// Captures frame `index` with the head at (`pan`, `tilt`) rad, labels it with `cnn` (or, with `None`, the
    /// simulator's label image: an oracle the caller must report) and runs both methods.
    pub fn step<B: Backend>(
        &mut self,
        session: &mut SimSession,
        perceiver: &Perceiver,
        cnn: Option<&mut CnnSegmenter<B>>,
        index: u64,
        pan: f64,
        tilt: f64,
    ) -> anyhow::Result<SweepFrame> {
        let mut times = StageTimes::default();
        let t = Instant::now();
        let (frame, truth) = session.capture(index, pan, tilt);
        times.render_ms = ms(t);

        let t = Instant::now();
        let cnn_labels = match cnn {
            Some(seg) => {
                Some(seg.segment_rgb(&frame.rgb).with_context(|| format!("segmenting frame {index}"))?)
            }
            None => None,
        };
        let labels = cnn_labels.as_ref().unwrap_or(&truth.labels_rgb);
        times.segment_ms = ms(t);

        let t = Instant::now();
        let single = perceiver.single_frame(&frame, labels, &self.previous_single)?;
        for (k, est) in single.iter().enumerate() {
            self.previous_single[k] = est.t_world_object.as_ref().ok().copied();
        }
        times.single_ms = ms(t);

        let dsr = self.fuse_and_register(perceiver, &frame, labels)?;
        times.fuse_ms = dsr.fuse_ms;
        times.fused_ms = dsr.extract_ms + dsr.register_ms;
        let DsrStep { fused, surfels, .. } = dsr;

        Ok(SweepFrame { frame, truth, cnn_labels, single, fused, surfels, times })
    }

    /// The SegICP-DSR half of [`Sweep::step`] on a captured `frame` with its `labels`: fuse it into the map
    /// (the first frame placed at its kinematic prior), extract the tracked objects' cloud and register every
    /// object on it, warm-started from the previous frame's estimates (then replaced by these).
    pub fn fuse_and_register(
        &mut self,
        perceiver: &Perceiver,
        frame: &Frame,
        labels: &GrayImage,
    ) -> anyhow::Result<DsrStep> {
        let t = Instant::now();
        let t_world_ir_prior = perceiver.t_world_ir(&frame.joints)?;
        if self.frames == 0 {
            self.fusion.set_initial_pose(t_world_ir_prior);
        }
        let report = self
            .fusion
            .process(&FrameInput {
                index: frame.index,
                time_s: frame.time_s,
                depth: &frame.depth_mm,
                depth_scale_m: 0.001,
                rgb: Some(&frame.rgb),
                labels: Some(labels),
                t_world_prior: Some(t_world_ir_prior),
            })
            .with_context(|| format!("fusing frame {}", frame.index))?;
        self.frames += 1;
        self.last_t_world_camera = Some(report.t_world_camera);
        let fuse_ms = ms(t);

        let t = Instant::now();
        let tracked = perceiver.tracked_labels();
        let origin = report.t_world_camera * Point3::origin();
        let map_cloud = map_to_cloud(self.fusion.map(), REGISTRATION_MIN_CONFIDENCE, Some(&tracked), origin);
        let extract_ms = ms(t);
        let t = Instant::now();
        let fused = perceiver.fused(&map_cloud, &self.previous_fused);
        for (k, est) in fused.iter().enumerate() {
            self.previous_fused[k] = est.t_world_object.as_ref().ok().copied();
        }
        let register_ms = ms(t);
        Ok(DsrStep { fused, surfels: report.surfels, fuse_ms, extract_ms, register_ms })
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
