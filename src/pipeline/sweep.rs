//! One look at the scene, frame by frame, as the robot runs it: capture a Kinect1 frame with the head at the
//! next pose, label it (CNN or oracle), register every tracked object in that frame alone (SegICP), fuse the
//! frame into the dense semantic map and register again on the map fused so far (SegICP-DSR).
//!
//! `dsr demo`, the experiments and `dsr bench pipeline` run the same loop; a [`Sweep`] is one independent look
//! (a fresh map and fresh pruning priors), so an experiment that needs independent estimates starts a new one.
//!
//! What depends on what: capturing frame k+1 needs only the simulator and the head pose; labelling it needs only
//! its image; SegICP on frame k needs frame k's image, labels and SegICP's previous estimates; fusing frame k
//! needs its labels and the map after frame k-1, and SegICP-DSR the map after frame k. So a
//! [`Schedule::Pipelined`] sweep captures and labels the next frame beside this frame's SegICP, fusion and
//! SegICP-DSR (two tasks on the one rayon pool, as a sensor + segmentation node and a mapping node would run on
//! the robot), while [`Schedule::Sequential`] runs each frame's stages one after another. Every stage reads the
//! same inputs in both, so both give the same frames, labels, maps and estimates, bit for bit; only the stage
//! timings differ (pipelined stages share the cores with the stages beside them).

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

/// What the reports say about stage times in a pipelined sweep.
pub const OVERLAP_NOTE: &str = "Stage times are each stage's own wall time. In a pipelined sweep (the default; \
    --sequential runs the stages one after another) the next frame's capture and segmentation run beside this \
    frame's SegICP, fusion and SegICP-DSR on the same cores, so the stages overlap, slow each other and add up to \
    more than the frame's share of the sweep's wall time.";

/// How a [`Sweep`] orders its frames' stages (the estimates are the same either way).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Schedule {
    /// Each frame's stages one after another: capture, label, SegICP, fuse, SegICP-DSR.
    Sequential,
    /// The next frame's capture and labelling beside this frame's SegICP, fusion and SegICP-DSR.
    #[default]
    Pipelined,
}

impl Schedule {
    /// `Sequential` when `sequential`, else `Pipelined` (for a `--sequential` flag).
    pub fn from_sequential_flag(sequential: bool) -> Self {
        if sequential {
            Schedule::Sequential
        } else {
            Schedule::Pipelined
        }
    }

    /// Lower-case name, as in records.
    pub fn name(self) -> &'static str {
        match self {
            Schedule::Sequential => "sequential",
            Schedule::Pipelined => "pipelined",
        }
    }
}

/// One frame of a sweep to capture: its index (the sensor-noise stream and the capture time) and the head pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameRequest {
    /// Frame index.
    pub index: u64,
    /// Head pan, rad.
    pub pan: f64,
    /// Head tilt, rad.
    pub tilt: f64,
}

impl FrameRequest {
    /// The frames 0..`frames` of a sweep over `head` poses (pan, tilt; rad, at least one), cycling from pose
    /// `start`.
    pub fn plan(head: &[(f64, f64)], start: usize, frames: usize) -> Vec<Self> {
        (0..frames)
            .map(|i| {
                let (pan, tilt) = head[(start + i) % head.len()];
                Self { index: i as u64, pan, tilt }
            })
            .collect()
    }
}

/// Where a sweep's frames come from: the simulator ([`SimSession`], the product's looks) or frames captured
/// beforehand ([`RecordedFrames`], to time perception without the simulator's rendering beside it).
pub trait FrameSource: Send {
    /// Frame `index` with the head at (`pan`, `tilt`) rad, and its truth (scoring and oracle modes only).
    fn capture(&mut self, index: u64, pan: f64, tilt: f64) -> anyhow::Result<(Frame, FrameTruth)>;
}

impl FrameSource for SimSession {
    fn capture(&mut self, index: u64, pan: f64, tilt: f64) -> anyhow::Result<(Frame, FrameTruth)> {
        Ok(SimSession::capture(self, index, pan, tilt))
    }
}

/// Frames captured beforehand for a [`FrameRequest`] plan, handed out by index (copies).
pub struct RecordedFrames {
    plan: Vec<FrameRequest>,
    frames: Vec<(Frame, FrameTruth)>,
}

impl RecordedFrames {
    /// Captures every frame of `plan` from `source` now.
    pub fn capture(source: &mut impl FrameSource, plan: &[FrameRequest]) -> anyhow::Result<Self> {
        let frames =
            plan.iter().map(|r| source.capture(r.index, r.pan, r.tilt)).collect::<anyhow::Result<_>>()?;
        Ok(Self { plan: plan.to_vec(), frames })
    }
}

impl FrameSource for RecordedFrames {
    fn capture(&mut self, index: u64, pan: f64, tilt: f64) -> anyhow::Result<(Frame, FrameTruth)> {
        let at = self
            .plan
            .iter()
            .position(|r| *r == FrameRequest { index, pan, tilt })
            .with_context(|| format!("no recorded frame {index} at pan {pan} rad, tilt {tilt} rad"))?;
        Ok(self.frames[at].clone())
    }
}

/// Wall time of each stage of one frame, milliseconds. Each stage is timed on its own; in a
/// [`Schedule::Pipelined`] sweep the capture and segmentation of a frame ran beside the previous frame's SegICP,
/// fusion and SegICP-DSR, so stages overlap, each is slowed by the other's use of the cores, and their sum is
/// more than the frame's share of the sweep's wall time ([`StageTimes::frame_ms`]).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct StageTimes {
    /// Rendering the Kinect1 frame (depth, RGB, noise): the simulator's cost, not the robot's.
    pub render_ms: f64,
    /// Segmentation (CNN forward pass; ~0 for oracle labels).
    pub segment_ms: f64,
    /// Depth to points + SegICP on the frame, all tracked objects.
    pub single_ms: f64,
    /// The depth-to-labelled-points part of `single_ms` (records written before this field: 0).
    #[serde(default)]
    pub points_ms: f64,
    /// Fusing the frame into the surfel map.
    pub fuse_ms: f64,
    /// Map to labelled cloud + SegICP on it, all tracked objects.
    pub fused_ms: f64,
    /// The map-to-cloud part of `fused_ms` (records written before this field: 0).
    #[serde(default)]
    pub extract_ms: f64,
    /// Wall time of the [`Sweep::step`] call that returned the frame (records written before this field: 0).
    /// Sequential: the sum of the stages. Pipelined: this frame's SegICP, fusion and SegICP-DSR beside the
    /// next frame's capture and segmentation (the first frame's call also captures and labels it first).
    /// Summed over a sweep's frames it is the sweep's wall time either way.
    #[serde(default)]
    pub frame_ms: f64,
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

/// A captured and labelled frame waiting for perception.
struct Captured {
    request: FrameRequest,
    frame: Frame,
    truth: FrameTruth,
    cnn_labels: Option<GrayImage>,
    render_ms: f64,
    segment_ms: f64,
}

impl Captured {
    /// The labels perception uses: the CNN's, or the simulator's label image when no CNN ran (the oracle
    /// mode, reported by the caller). Nothing else of the truth reaches perception.
    fn labels(&self) -> &GrayImage {
        self.cnn_labels.as_ref().unwrap_or(&self.truth.labels_rgb)
    }
}

/// Captures `request` and labels it with `cnn` (none: the oracle's label image is used later).
fn capture_and_label<B: Backend, S: FrameSource>(
    source: &mut S,
    cnn: Option<&mut CnnSegmenter<B>>,
    request: FrameRequest,
) -> anyhow::Result<Captured> {
    let t = Instant::now();
    let (frame, truth) = source.capture(request.index, request.pan, request.tilt)?;
    let render_ms = ms(t);
    let t = Instant::now();
    let cnn_labels = match cnn {
        Some(seg) => {
            Some(seg.segment_rgb(&frame.rgb).with_context(|| format!("segmenting frame {}", request.index))?)
        }
        None => None,
    };
    Ok(Captured { request, frame, truth, cnn_labels, render_ms, segment_ms: ms(t) })
}

/// One independent look: its own surfel map and its own pruning priors (the previous frame's estimates).
pub struct Sweep {
    fusion: Fusion,
    params: FusionParams,
    schedule: Schedule,
    /// The next frame, captured and labelled during the previous step (pipelined).
    pending: Option<Captured>,
    /// Whether single-frame SegICP runs on each frame (off: SegICP-DSR only, as a robot would deploy it).
    single_frame: bool,
    previous_single: Vec<Option<Isometry3<f64>>>,
    previous_fused: Vec<Option<Isometry3<f64>>>,
    frames: usize,
    last_t_world_camera: Option<Isometry3<f64>>,
}

impl Sweep {
    /// A new look for `perceiver` (its believed camera sets the fusion's sensor model), its frames run in
    /// `schedule`.
    pub fn new(perceiver: &Perceiver, params: FusionParams, schedule: Schedule) -> anyhow::Result<Self> {
        let fusion = Fusion::new(&SensorSetup::kinect(&perceiver.rig), params.clone())
            .context("creating the fusion")?;
        let n = perceiver.models.len();
        Ok(Self {
            fusion,
            params,
            schedule,
            pending: None,
            single_frame: true,
            previous_single: vec![None; n],
            previous_fused: vec![None; n],
            frames: 0,
            last_t_world_camera: None,
        })
    }

    /// The same look without single-frame SegICP: each frame is only fused and registered on the map
    /// (SegICP-DSR), as a robot that deploys SegICP-DSR would run it; [`SweepFrame::single`] stays empty.
    pub fn without_single_frame(mut self) -> Self {
        self.single_frame = false;
        self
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

    /// Runs frame `plan[i]` of the sweep's `plan` ([`FrameRequest::plan`]): captures it (unless the previous
    /// step already did), labels it with `cnn` (or, with `None`, the simulator's label image: an oracle the
    /// caller must report), runs SegICP on it, fuses it and runs SegICP-DSR on the map. A
    /// [`Schedule::Pipelined`] sweep captures and labels `plan[i + 1]` beside this frame's perception and keeps
    /// it for the next call.
    ///
    /// # Errors
    /// `i` is out of the plan; segmentation, fusion or the head kinematics fail; or the frame prepared in the
    /// previous step is not `plan[i]` (steps out of order).
    pub fn step<B: Backend + Send, S: FrameSource>(
        &mut self,
        session: &mut S,
        perceiver: &Perceiver,
        mut cnn: Option<&mut CnnSegmenter<B>>,
        plan: &[FrameRequest],
        i: usize,
    ) -> anyhow::Result<SweepFrame> {
        let t0 = Instant::now();
        let this = *plan.get(i).with_context(|| format!("frame {i} of a {}-frame plan", plan.len()))?;
        let next = plan.get(i + 1).copied();
        let captured = match self.pending.take() {
            Some(p) if p.request == this => p,
            Some(p) => anyhow::bail!(
                "the sweep prepared frame {} ({:?}) but was asked for frame {} ({this:?})",
                p.request.index,
                p.request,
                this.index
            ),
            None => capture_and_label(session, cnn.as_deref_mut(), this)?,
        };
        let (prepared, perceived) = match (self.schedule, next) {
            (Schedule::Pipelined, Some(next)) => rayon::join(
                || capture_and_label(session, cnn, next).map(Some),
                || self.perceive(perceiver, &captured),
            ),
            _ => (Ok(None), self.perceive(perceiver, &captured)),
        };
        // This frame's error first, as in the sequential order.
        let (single, [single_ms, points_ms], dsr) = perceived?;
        self.pending = prepared?;
        let Captured { frame, truth, cnn_labels, render_ms, segment_ms, .. } = captured;
        let times = StageTimes {
            render_ms,
            segment_ms,
            single_ms,
            points_ms,
            fuse_ms: dsr.fuse_ms,
            fused_ms: dsr.extract_ms + dsr.register_ms,
            extract_ms: dsr.extract_ms,
            frame_ms: ms(t0),
        };
        let DsrStep { fused, surfels, .. } = dsr;
        Ok(SweepFrame { frame, truth, cnn_labels, single, fused, surfels, times })
    }

    /// Both methods on a captured frame: SegICP on the frame (warm-started from the previous frame's estimates,
    /// then replaced by these; with its ms and that of its depth-to-points part), then
    /// [`Sweep::fuse_and_register`].
    fn perceive(
        &mut self,
        perceiver: &Perceiver,
        c: &Captured,
    ) -> anyhow::Result<(Vec<ObjectEstimate>, [f64; 2], DsrStep)> {
        let labels = c.labels();
        if !self.single_frame {
            let dsr = self.fuse_and_register(perceiver, &c.frame, labels)?;
            return Ok((Vec::new(), [0.0, 0.0], dsr));
        }
        let t = Instant::now();
        let cloud = perceiver.frame_cloud(&c.frame, labels)?;
        let points_ms = ms(t);
        let single = perceiver.register_frame(&cloud, &c.frame.joints, &self.previous_single)?;
        drop(cloud);
        for (k, est) in single.iter().enumerate() {
            self.previous_single[k] = est.t_world_object.as_ref().ok().copied();
        }
        let single_ms = ms(t);
        let dsr = self.fuse_and_register(perceiver, &c.frame, labels)?;
        Ok((single, [single_ms, points_ms], dsr))
    }

    /// The SegICP-DSR half of [`Sweep::step`] on a captured `frame` with its `labels`: fuse it into the map
    /// (the first frame placed at its kinematic prior), extract the tracked objects' cloud and register every
    /// object on it, warm-started from the previous frame's estimates (then replaced by these).
    fn fuse_and_register(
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
        // No field of view on the map cloud: the map holds what earlier frames saw beyond the latest frame's
        // images, and judging hypotheses by the latest view alone lost more than it won (`dsr exp1 --scenes 12
        // --shard 0/2 --upright`: SegICP-DSR 97.6 -> 96.5 %, the engine 100 -> 97.7 %).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::estimate::{CameraBelief, LabelSource};
    use perception::segmentation::PureRustBackend;
    use scenes::Scene;

    /// What a frame's perception produced, without timings: labels, both methods' poses and crop sizes,
    /// surfels.
    type Outcome = (Option<GrayImage>, Vec<(Result<Isometry3<f64>, String>, usize)>, usize);

    fn outcome(f: &SweepFrame) -> Outcome {
        let poses =
            f.single.iter().chain(&f.fused).map(|e| (e.t_world_object.clone(), e.crop_points)).collect();
        (f.cnn_labels.clone(), poses, f.surfels)
    }

    /// A short CNN-labelled sweep of the default scene in `schedule`; every frame's outcome.
    fn sweep(schedule: Schedule, frames: usize) -> Vec<Outcome> {
        sweep_from(schedule, frames, false, true)
    }

    /// [`sweep`] from the simulator or from frames `recorded` beforehand, with or without `single_frame`
    /// SegICP.
    fn sweep_from(schedule: Schedule, frames: usize, recorded: bool, single_frame: bool) -> Vec<Outcome> {
        let scene = Scene::resolve("oil_change").unwrap();
        let mut session = SimSession::new(&scene, 3, true).unwrap();
        let mut cnn: CnnSegmenter<PureRustBackend> =
            CnnSegmenter::load(concat!(env!("CARGO_MANIFEST_DIR"), "/models/segnet.onnx")).unwrap();
        let camera = CameraBelief::oracle(&session.device);
        let perceiver =
            Perceiver::with_camera(&camera, LabelSource::Cnn, session.inst.robot.t_world_base).unwrap();
        let plan = FrameRequest::plan(&session.head_poses(), 0, frames);
        let mut sweep = Sweep::new(&perceiver, sweep_fusion_params(), schedule).unwrap();
        if !single_frame {
            sweep = sweep.without_single_frame();
        }
        if recorded {
            let mut frames = RecordedFrames::capture(&mut session, &plan).unwrap();
            run(&mut sweep, &mut frames, &perceiver, &mut cnn, &plan)
        } else {
            run(&mut sweep, &mut session, &perceiver, &mut cnn, &plan)
        }
    }

    /// Every frame of `plan` through `sweep` from `source`; their outcomes.
    fn run<S: FrameSource>(
        sweep: &mut Sweep,
        source: &mut S,
        perceiver: &Perceiver,
        cnn: &mut CnnSegmenter<PureRustBackend>,
        plan: &[FrameRequest],
    ) -> Vec<Outcome> {
        (0..plan.len())
            .map(|i| {
                let f = sweep.step(source, perceiver, Some(&mut *cnn), plan, i).unwrap();
                assert_eq!(f.frame.index, i as u64);
                outcome(&f)
            })
            .collect()
    }

    #[test]
    fn pipelined_sweep_gives_the_sequential_estimates_bit_for_bit() {
        let sequential = sweep(Schedule::Sequential, 3);
        let pipelined = sweep(Schedule::Pipelined, 3);
        assert_eq!(sequential.len(), 3);
        // The sweep found things (an all-failure run would compare equal too).
        let last = &sequential[2];
        assert!(last.1.iter().any(|(pose, _)| pose.is_ok()), "no estimate in the last frame: {:?}", last.1);
        assert!(last.2 > 1000, "surfels {}", last.2);
        assert!(last.0.is_some(), "CNN labels");
        for (k, (s, p)) in sequential.iter().zip(&pipelined).enumerate() {
            assert!(s == p, "frame {k}: pipelined differs from sequential");
        }
    }

    #[test]
    fn segicp_dsr_alone_on_recorded_frames_gives_the_full_sweeps_map_estimates() {
        let full = sweep(Schedule::Sequential, 3);
        let alone = sweep_from(Schedule::Pipelined, 3, true, false);
        for (k, (f, a)) in full.iter().zip(&alone).enumerate() {
            // The full sweep's poses: SegICP's (3 objects), then SegICP-DSR's.
            assert_eq!(a.1.len(), 3, "frame {k}: SegICP-DSR only");
            assert!(f.1[3..] == a.1[..], "frame {k}: map estimates differ");
            assert_eq!((&f.0, f.2), (&a.0, a.2), "frame {k}: labels or surfels differ");
        }
        assert!(alone[2].1.iter().any(|(pose, _)| pose.is_ok()), "no map estimate: {:?}", alone[2].1);
    }

    #[test]
    fn a_pipelined_sweep_refuses_a_frame_other_than_the_one_it_prepared() {
        let scene = Scene::resolve("oil_change").unwrap();
        let mut session = SimSession::new(&scene, 3, true).unwrap();
        let camera = CameraBelief::oracle(&session.device);
        let perceiver =
            Perceiver::with_camera(&camera, LabelSource::Oracle, session.inst.robot.t_world_base).unwrap();
        let plan = FrameRequest::plan(&session.head_poses(), 0, 3);
        let mut sweep = Sweep::new(&perceiver, sweep_fusion_params(), Schedule::Pipelined).unwrap();
        let no_cnn = || None::<&mut CnnSegmenter<PureRustBackend>>;
        sweep.step(&mut session, &perceiver, no_cnn(), &plan, 0).unwrap();
        let err = sweep
            .step(&mut session, &perceiver, no_cnn(), &plan, 2)
            .err()
            .expect("frame 2 asked while frame 1 was prepared");
        let msg = err.to_string();
        assert!(msg.contains("prepared frame 1") && msg.contains("asked for frame 2"), "{msg}");
    }
}
