//! What the grasp and insertion experiments share: the perception options on the command line, the robot's
//! perception built once per run (believed camera from the calibration, CNN, the engine model), and one look
//! at a placed engine run through [`crate::pipeline::sweep::Sweep`].

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use image::GrayImage;
use nalgebra::Isometry3;
use perception::registration::{pose_error, PoseError};
use perception::segmentation::{CnnSegmenter, PureRustBackend};
use robots::kinect_device::DEFAULT_DEVICE_SEED;
use robots::models::system;
use robots::Kinect1Device;
use scenes::{ObjectClass, Scene, SceneInstance};
use serde::{Deserialize, Serialize};

use crate::commands::demo::{CalibrationArg, LabelsArg};
use crate::pipeline::calibration::{
    cache_path, camera_belief, CalibrationOptions, CalibrationUsed, DEMO_VIEWS,
};
use crate::pipeline::capture::SimSession;
use crate::pipeline::estimate::{
    CalibrationSource, CameraBelief, LabelSource, Method, ObjectEstimate, Perceiver,
};
use crate::pipeline::sweep::{sweep_fusion_params, FrameRequest, Schedule, StageTimes, Sweep};
use perception::fusion::FusionParams;

use super::placement::EnginePlacement;
use super::pose_stats::xyz_rpy;

/// Perception options of the experiments (the same meaning as in `dsr demo`).
#[derive(Clone, Debug, Args)]
pub struct PerceptionOptions {
    /// Labels perception uses: the segmentation CNN, or the simulator's label images (oracle).
    #[arg(long, value_enum, default_value = "cnn")]
    pub labels: LabelsArg,
    /// The segmentation model for `--labels cnn`.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/models/segnet.onnx"))]
    pub model: PathBuf,
    /// Camera parameters perception uses: calibrated (the cached calibration of this device, made first if
    /// missing), nominal (uncalibrated) or oracle (the true device).
    #[arg(long, value_enum, default_value = "calibrated")]
    pub calibration: CalibrationArg,
    /// Which Kinect the robot carries (`robots::Kinect1Device::true_device(seed)`).
    #[arg(long, default_value_t = DEFAULT_DEVICE_SEED)]
    pub device_seed: u64,
    /// Calibration file of the device; default `<calibration-cache>/kinect1_device_<device-seed>.toml`.
    #[arg(long)]
    pub calibration_file: Option<PathBuf>,
    /// Directory of cached calibrations, one file per device seed.
    #[arg(long, default_value = "out/calibration")]
    pub calibration_cache: PathBuf,
    /// Arm poses of the calibration when one is made.
    #[arg(long, default_value_t = DEMO_VIEWS)]
    pub calibration_views: usize,
    /// TOML file of fusion parameter overrides on top of the experiments' fusion settings
    /// (`pipeline::sweep::sweep_fusion_params`; any `perception::fusion::FusionParams` fields by name, e.g.
    /// `mode = "IcpLabel"`); recorded in the manifest.
    #[arg(long)]
    pub fusion_params: Option<PathBuf>,
    /// Run each look's frames stage after stage instead of pipelined (the next frame's capture and CNN beside
    /// this frame's SegICP, fusion and SegICP-DSR); the records are the same either way but for the timings,
    /// so it is not part of the recorded configuration.
    #[arg(long)]
    pub sequential: bool,
    /// Register with the upright prior: the engine, funnel and bottle stand on the table, so only their
    /// heading and position are fitted (4 DoF about the world's up, from the kinematics), for both methods.
    /// Off: SegICP as published (6 DoF). Recorded in the manifest.
    #[arg(long)]
    pub upright: bool,
    /// Flip averaging in the CNN: it also segments each frame mirrored and averages the two probability maps
    /// (held-out IoU 0.950 -> 0.954, twice the inference time). Off by default; recorded in the manifest.
    #[arg(long)]
    pub flip_average: bool,
}

/// The perception configuration as recorded in manifests (what must match across shards).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerceptionConfig {
    /// Label source.
    pub labels: LabelSource,
    /// Calibration source.
    pub calibration: CalibrationSource,
    /// Device seed of the robot's Kinect.
    pub device_seed: u64,
    /// File name of the segmentation model (CNN labels only).
    pub model: Option<String>,
    /// The fusion parameters of SegICP-DSR's map (manifests written before this field: the defaults).
    #[serde(default = "sweep_fusion_params")]
    pub fusion: FusionParams,
    /// Registration with the upright prior (`--upright`; manifests written before this field: off).
    #[serde(default)]
    pub upright: bool,
    /// CNN flip averaging (`--flip-average`; manifests written before this field: off).
    #[serde(default)]
    pub flip_average: bool,
}

impl PerceptionOptions {
    /// The label source chosen.
    pub fn label_source(&self) -> LabelSource {
        match self.labels {
            LabelsArg::Cnn => LabelSource::Cnn,
            LabelsArg::Oracle => LabelSource::Oracle,
        }
    }

    /// The calibration source chosen.
    pub fn calibration_source(&self) -> CalibrationSource {
        match self.calibration {
            CalibrationArg::Calibrated => CalibrationSource::Calibrated,
            CalibrationArg::Nominal => CalibrationSource::Nominal,
            CalibrationArg::Oracle => CalibrationSource::Oracle,
        }
    }

    /// The camera parameters perception believes (calibrating and caching first if asked and missing), where
    /// they came from, and the CNN when labels are the CNN's: what every experiment's perception is built on.
    pub fn camera_and_cnn(
        &self,
    ) -> anyhow::Result<(CameraBelief, CalibrationUsed, Option<CnnSegmenter<PureRustBackend>>)> {
        let sys = system();
        let device =
            Kinect1Device::true_device(&sys.tree, self.device_seed).context("the true Kinect1 device")?;
        let calibration_file = self
            .calibration_file
            .clone()
            .unwrap_or_else(|| cache_path(&self.calibration_cache, self.device_seed));
        let calib_opts =
            CalibrationOptions { views: self.calibration_views, ..CalibrationOptions::default() };
        let (camera, calibration_used) = camera_belief(
            self.calibration_source(),
            &sys,
            &device,
            self.device_seed,
            &calibration_file,
            &calib_opts,
            false,
        )?;
        let cnn = match self.labels {
            LabelsArg::Oracle => None,
            LabelsArg::Cnn => Some(
                CnnSegmenter::load(&self.model)
                    .with_context(|| format!("loading the segmentation model {}", self.model.display()))?
                    .with_flip_average(self.flip_average),
            ),
        };
        Ok((camera, calibration_used, cnn))
    }

    /// The fusion parameters: the experiments' settings with the `--fusion-params` overrides.
    ///
    /// # Errors
    /// The overrides file cannot be read, is not valid TOML, names an unknown field or a bad value.
    pub fn fusion(&self) -> anyhow::Result<FusionParams> {
        Ok(sweep_fusion_params().with_overrides(self.fusion_params.as_deref())?)
    }

    /// The configuration to record.
    ///
    /// # Errors
    /// See [`PerceptionOptions::fusion`].
    pub fn config(&self) -> anyhow::Result<PerceptionConfig> {
        let labels = self.label_source();
        Ok(PerceptionConfig {
            labels,
            calibration: self.calibration_source(),
            device_seed: self.device_seed,
            model: (labels == LabelSource::Cnn)
                .then(|| self.model.file_name().map(|f| f.to_string_lossy().into_owned()))
                .flatten(),
            fusion: self.fusion()?,
            upright: self.upright,
            flip_average: self.flip_average && labels == LabelSource::Cnn,
        })
    }
}

/// The robot's perception for a run: built once, used for every look.
pub struct ExperimentPerception {
    /// SegICP / SegICP-DSR on the engine only (the experiments register nothing else).
    pub perceiver: Perceiver,
    /// The CNN, for CNN labels.
    pub cnn: Option<CnnSegmenter<PureRustBackend>>,
    /// Where the camera parameters came from.
    pub calibration_used: CalibrationUsed,
    /// Device seed of the robot's Kinect.
    pub device_seed: u64,
    /// Fusion parameters of the looks' maps.
    pub fusion: FusionParams,
    /// How the looks' frames are scheduled.
    pub schedule: Schedule,
}

impl ExperimentPerception {
    /// Loads the CNN, gets the camera parameters (calibrating if asked and not cached) and builds the engine
    /// model for the robot of `scene`; the looks fuse with `fusion` (the run's recorded
    /// [`PerceptionConfig::fusion`], so the overrides file is read once).
    pub fn new(scene: &Scene, opts: &PerceptionOptions, fusion: FusionParams) -> anyhow::Result<Self> {
        let (camera, calibration_used, cnn) = opts.camera_and_cnn()?;
        let mut perceiver = Perceiver::with_camera(&camera, opts.label_source(), scene.robot.t_world_base)?;
        perceiver.upright = opts.upright;
        perceiver.models.retain(|m| m.class == ObjectClass::Engine);
        anyhow::ensure!(perceiver.models.len() == 1, "perception has no engine model");
        Ok(Self {
            perceiver,
            cnn,
            calibration_used,
            device_seed: opts.device_seed,
            fusion,
            schedule: Schedule::from_sequential_flag(opts.sequential),
        })
    }
}

/// One frame's engine estimate from one method, scored.
#[derive(Clone, Debug)]
pub struct EngineFrameEstimate {
    /// Frame number within the look (0-based).
    pub frame: usize,
    /// The method.
    pub method: Method,
    /// The estimate.
    pub estimate: ObjectEstimate,
    /// Its error against the true engine pose.
    pub error: Option<PoseError>,
    /// The frame's stage timings.
    pub times: StageTimes,
    /// Capture time of the frame, s.
    pub time_s: f64,
    /// Surfels in the map after the frame.
    pub surfels: usize,
    /// Intersection over union of the CNN's engine pixels with the true ones (CNN labels only).
    pub engine_iou: Option<f64>,
}

/// One look at a placed engine: every frame's estimates from both methods and the final ones.
pub struct Look {
    /// Seed of this look's sensor noise.
    pub noise_seed: u64,
    /// Head-trajectory index of the look's first frame.
    pub start: usize,
    /// Per frame and method, in frame order (SegICP then SegICP-DSR).
    pub estimates: Vec<EngineFrameEstimate>,
    /// The last frame's SegICP estimate (`T_world_engine`).
    pub final_single: Option<Isometry3<f64>>,
    /// The SegICP-DSR estimate on the map fused over the whole look.
    pub final_fused: Option<Isometry3<f64>>,
}

/// A simulated session of `placement` (the true scene; its truth drives only rendering and scoring).
pub fn session(scene: &Scene, placement: &EnginePlacement, device_seed: u64) -> anyhow::Result<SimSession> {
    let s = placement.scene(scene)?;
    SimSession::with_device(&s, placement.scene_seed, device_seed, true)
}

/// The true engine pose of an instance.
pub fn true_engine(inst: &SceneInstance) -> anyhow::Result<Isometry3<f64>> {
    Ok(inst.first_of_class(ObjectClass::Engine).context("the scene has no engine")?.t_world_object)
}

/// Runs one independent look: `frames` head poses of the scene's trajectory from index `start` (cycling),
/// with sensor noise seeded by `noise_seed` and a fresh map. `on_frame` is called after each frame.
pub fn look(
    session: &mut SimSession,
    perception: &mut ExperimentPerception,
    start: usize,
    frames: usize,
    noise_seed: u64,
    mut on_frame: impl FnMut(),
) -> anyhow::Result<Look> {
    anyhow::ensure!(frames > 0, "a look needs at least one frame");
    session.kinect.seed = noise_seed;
    let t_true = true_engine(&session.inst)?;
    let head = session.head_poses();
    let perceiver = &perception.perceiver;
    let symmetry = perceiver.models[0].symmetry;
    let mut sweep = Sweep::new(perceiver, perception.fusion.clone(), perception.schedule)?;
    let mut estimates = Vec::with_capacity(2 * frames);
    let plan = FrameRequest::plan(&head, start, frames);
    for i in 0..frames {
        let f = sweep.step(session, perceiver, perception.cnn.as_mut(), &plan, i)?;
        let engine_iou =
            f.cnn_labels.as_ref().map(|l| class_iou(l, &f.truth.labels_rgb, ObjectClass::Engine.id()));
        let t_true = f
            .truth
            .objects
            .iter()
            .find(|o| o.class_id == ObjectClass::Engine.id())
            .map(|o| o.t_world_object)
            .unwrap_or(t_true);
        for (method, est) in [(Method::SegIcp, &f.single[0]), (Method::SegIcpDsr, &f.fused[0])] {
            let error = est.t_world_object.as_ref().ok().map(|t| pose_error(t, &t_true, &symmetry));
            estimates.push(EngineFrameEstimate {
                frame: i,
                method,
                estimate: est.clone(),
                error,
                times: f.times,
                time_s: f.frame.time_s,
                surfels: f.surfels,
                engine_iou,
            });
        }
        on_frame();
    }
    Ok(Look {
        noise_seed,
        start,
        estimates,
        final_single: sweep.last_single()[0],
        final_fused: sweep.last_fused()[0],
    })
}

/// [`xyz_rpy`] of an estimate, when there is one.
pub fn estimate_xyz_rpy(est: &ObjectEstimate) -> Option<[f64; 6]> {
    est.t_world_object.as_ref().ok().map(xyz_rpy)
}

/// Intersection over union of the pixels labelled `class` in two label images of one size (1 when neither has
/// any).
pub fn class_iou(a: &GrayImage, b: &GrayImage, class: u8) -> f64 {
    let (mut inter, mut union) = (0usize, 0usize);
    for (pa, pb) in a.pixels().zip(b.pixels()) {
        let (x, y) = (pa[0] == class, pb[0] == class);
        inter += (x && y) as usize;
        union += (x || y) as usize;
    }
    if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    }
}
