//! Perception as the robot runs it: joint state + depth + labels -> object poses in the world, by SegICP on one
//! frame and by SegICP on the fused semantic map (SegICP-DSR).
//!
//! Perception never reads the simulator's truth: the camera pose comes from the published joint state through
//! the robot's kinematics and the believed camera parameters ([`CameraBelief`]: calibrated by default, or
//! nominal, or the simulator's true device as a reported oracle); labels come from a [`LabelSource`]. Oracle
//! sources are named in every record.

use std::time::Instant;

use anyhow::Context;
use image::GrayImage;
use nalgebra::{Isometry3, Unit, Vector3};
use perception::calibration::Calibration;
use perception::candidates::CandidateParams;
use perception::cloud::{crop_label, main_part, DepthParams, DepthProjector, MainPartParams, PointCloud};
use perception::registration::{ObjectModel, PoseEstimate, SegIcp, SegIcpParams};
use rayon::prelude::*;
use robots::models::system;
use robots::sensor::{Frame, JointState};
use robots::{Kinect1Device, Kinect1Rig, SystemModel};
use scenes::ObjectKind;
use serde::{Deserialize, Serialize};

/// Where the label images come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LabelSource {
    /// The simulator's true label image (an oracle segmentation).
    Oracle,
    /// The segmentation CNN (`models/segnet.onnx`) on the RGB image.
    Cnn,
}

/// Where the camera parameters come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationSource {
    /// The device's nominal (factory) parameters: what an uncalibrated robot uses.
    Nominal,
    /// A calibration file fitted by `dsr calibrate` (the default: what the robot runs with).
    #[default]
    Calibrated,
    /// The simulator's true device (an oracle calibration).
    Oracle,
}

impl CalibrationSource {
    /// Display name (`nominal`, `calibrated`, `oracle`).
    pub fn name(self) -> &'static str {
        match self {
            CalibrationSource::Nominal => "nominal",
            CalibrationSource::Calibrated => "calibrated",
            CalibrationSource::Oracle => "oracle",
        }
    }
}

/// The camera parameters perception believes: the rig (intrinsics, distortion, `T_ir_rgb`) and the IR
/// camera's mounting on the head tilt link, with where they came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraBelief {
    /// Believed rig (projector and depth range are the nominal ones unless the source knows better).
    pub rig: Kinect1Rig,
    /// Believed `T_tilt_ir`: IR optical frame in `head_tilt_link`.
    pub t_tilt_ir: Isometry3<f64>,
    /// Where these came from.
    pub source: CalibrationSource,
}

impl CameraBelief {
    /// The data sheet and the URDF: an uncalibrated robot.
    pub fn nominal(sys: &SystemModel) -> Self {
        let t_tilt_ir = sys.tree.relative_pose(&sys.tree.zero_q(), sys.links.head_tilt, sys.links.kinect_ir);
        Self { rig: Kinect1Rig::nominal(), t_tilt_ir, source: CalibrationSource::Nominal }
    }

    /// A fitted calibration: its cameras, `T_ir_rgb` and head mounting (projector and range nominal).
    pub fn calibrated(calibration: &Calibration) -> Self {
        Self {
            rig: calibration.apply_to_rig(&Kinect1Rig::nominal()),
            t_tilt_ir: calibration.params.t_tilt_ir,
            source: CalibrationSource::Calibrated,
        }
    }

    /// The simulator's true device (an oracle calibration; reported as such).
    pub fn oracle(device: &Kinect1Device) -> Self {
        Self { rig: device.rig, t_tilt_ir: device.t_tilt_ir, source: CalibrationSource::Oracle }
    }
}

/// The registration method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Method {
    /// SegICP on the current frame alone.
    #[serde(rename = "segicp")]
    SegIcp,
    /// SegICP on the dense semantic map fused up to the current frame.
    #[serde(rename = "segicp-dsr")]
    SegIcpDsr,
}

impl Method {
    /// Display name.
    pub fn name(self) -> &'static str {
        match self {
            Method::SegIcp => "SegICP",
            Method::SegIcpDsr => "SegICP-DSR",
        }
    }
}

/// Voxel side of the connectivity that splits an object's crop into parts, metres (parts more than about
/// 5 cm apart separate).
pub const CROP_CLUSTER_CELL_M: f64 = 0.015;

/// The objects perception registers (their symmetries come from [`ObjectModel::for_kind`]).
pub const TRACKED_OBJECTS: [ObjectKind; 3] = [ObjectKind::Engine, ObjectKind::Funnel, ObjectKind::OilBottle];

/// One object's estimate from one method.
#[derive(Clone, Debug)]
pub struct ObjectEstimate {
    /// Object name.
    pub object: String,
    /// `T_world_object` estimated, or why there is none.
    pub t_world_object: Result<Isometry3<f64>, String>,
    /// The estimator's own output (cloud frame, metric, diagnostics), when it ran.
    pub estimate: Option<PoseEstimate>,
    /// Points in the object's crop.
    pub crop_points: usize,
    /// Wall time of crop + registration, ms.
    pub ms: f64,
}

/// The robot's perception: kinematics, believed camera parameters, object models with cached candidates.
pub struct Perceiver {
    /// The camera parameters perception believes.
    pub rig: Kinect1Rig,
    /// Where `rig` came from.
    pub calibration: CalibrationSource,
    /// Believed `T_tilt_ir`: IR optical frame in `head_tilt_link`.
    pub t_tilt_ir: Isometry3<f64>,
    /// Where labels come from.
    pub labels: LabelSource,
    /// Pose of the robot base in the world (the robot's installation, not object truth).
    pub t_world_base: Isometry3<f64>,
    sys: SystemModel,
    projector: DepthProjector,
    /// Object models (mesh + candidates), in [`TRACKED_OBJECTS`] order.
    pub models: Vec<ObjectModel>,
    /// Register with the upright prior ([`SegIcp::estimate_upright`]): the tracked objects stand on the
    /// table, so each is held with its +z along the world's up, taken through the believed camera pose
    /// (kinematics + calibration), and only its heading and position are fitted. Off by default: SegICP as
    /// published solves all 6 DoF.
    pub upright: bool,
    segicp: SegIcp,
}

impl Perceiver {
    /// Builds models and candidate caches (the expensive part, done once), with the camera `rig` at the
    /// URDF's head mounting. Prefer [`Perceiver::with_camera`], which takes the mounting too.
    #[allow(dead_code)] // the pre-calibration signature, kept for source compatibility
    pub fn new(
        rig: Kinect1Rig,
        calibration: CalibrationSource,
        labels: LabelSource,
        t_world_base: Isometry3<f64>,
    ) -> anyhow::Result<Self> {
        let nominal = CameraBelief::nominal(&system());
        Self::with_camera(&CameraBelief { rig, source: calibration, ..nominal }, labels, t_world_base)
    }

    /// Builds models and candidate caches for the believed `camera` (rig and head mounting).
    pub fn with_camera(
        camera: &CameraBelief,
        labels: LabelSource,
        t_world_base: Isometry3<f64>,
    ) -> anyhow::Result<Self> {
        let (rig, calibration) = (camera.rig, camera.source);
        let projector = DepthProjector::new(rig.ir, rig.rgb, rig.t_ir_rgb.inverse());
        let models = TRACKED_OBJECTS
            .iter()
            .map(|kind| {
                ObjectModel::for_kind(kind, &CandidateParams::default())
                    .with_context(|| format!("building the {} model", kind.name()))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Self {
            rig,
            calibration,
            t_tilt_ir: camera.t_tilt_ir,
            labels,
            t_world_base,
            sys: system(),
            projector,
            models,
            upright: false,
            segicp: SegIcp::new(SegIcpParams::default()),
        })
    }

    /// `T_world_rgb` from the published joint state: base pose, head kinematics, the believed mounting and
    /// extrinsic.
    pub fn t_world_rgb(&self, joints: &JointState) -> anyhow::Result<Isometry3<f64>> {
        let mut q = self.sys.tree.zero_q();
        for (name, &value) in joints.names.iter().zip(&joints.positions) {
            if let Some(i) = self.sys.tree.q_index(name) {
                q[i] = value;
            }
        }
        let t_base_ir = self.sys.tree.link_pose(&q, self.sys.links.head_tilt) * self.t_tilt_ir;
        Ok(self.t_world_base * t_base_ir * self.rig.t_ir_rgb)
    }

    /// `T_world_ir` (the depth camera) from the published joint state, as [`Perceiver::t_world_rgb`].
    pub fn t_world_ir(&self, joints: &JointState) -> anyhow::Result<Isometry3<f64>> {
        Ok(self.t_world_rgb(joints)? * self.rig.t_ir_rgb.inverse())
    }

    /// The frame's labelled cloud in the RGB camera frame.
    pub fn frame_cloud(&self, frame: &Frame, labels: &GrayImage) -> anyhow::Result<PointCloud> {
        self.projector
            .points_from_depth_mm(&frame.depth_mm, Some(labels), &DepthParams::default())
            .with_context(|| format!("frame {}: depth to points", frame.index))
    }

    /// SegICP on a frame's labelled cloud ([`Perceiver::frame_cloud`], RGB camera frame) taken at `joints`:
    /// every tracked object, with `previous` estimates (world frame, same order as [`Perceiver::models`]) for
    /// pruning.
    pub fn register_frame(
        &self,
        cloud: &PointCloud,
        joints: &JointState,
        previous: &[Option<Isometry3<f64>>],
    ) -> anyhow::Result<Vec<ObjectEstimate>> {
        let t_world_rgb = self.t_world_rgb(joints)?;
        Ok(self.register_all(cloud, &t_world_rgb, previous))
    }

    /// The label ids of the tracked objects' crops ([`TRACKED_OBJECTS`] order): all that [`Perceiver::fused`]
    /// reads of a cloud.
    pub fn tracked_labels(&self) -> Vec<u8> {
        self.models.iter().map(|m| m.class.id()).collect()
    }

    /// SegICP on a world-frame labelled cloud (the fused map).
    pub fn fused(
        &self,
        cloud_world: &PointCloud,
        previous: &[Option<Isometry3<f64>>],
    ) -> Vec<ObjectEstimate> {
        self.register_all(cloud_world, &Isometry3::identity(), previous)
    }

    /// Every tracked object in a cloud whose frame is at `t_world_cloud`; `previous` are world-frame estimates.
    fn register_all(
        &self,
        cloud: &PointCloud,
        t_world_cloud: &Isometry3<f64>,
        previous: &[Option<Isometry3<f64>>],
    ) -> Vec<ObjectEstimate> {
        let t_cloud_world = t_world_cloud.inverse();
        // The objects in parallel: each estimate is independent of the others, and a warm-started one refines a
        // single hypothesis, mostly on one thread; run one after another they left the second core idle.
        self.models
            .par_iter()
            .enumerate()
            .map(|(i, model)| {
                let prev = previous
                    .get(i)
                    .copied()
                    .flatten()
                    .map(|t| PoseEstimate::oracle(&model.name, model.class, t_cloud_world * t));
                self.register(model, cloud, t_world_cloud, prev.as_ref())
            })
            .collect()
    }

    fn register(
        &self,
        model: &ObjectModel,
        cloud: &PointCloud,
        t_world_cloud: &Isometry3<f64>,
        previous: Option<&PoseEstimate>,
    ) -> ObjectEstimate {
        let t0 = Instant::now();
        // Far patches the segmentation gave this label (clutter, edge smears) would drag the crop's centroid,
        // every candidate's initial translation, off the object: keep the crop's main part, with the model's
        // own size (never a truth) deciding how far a split-off piece may lie.
        let crop = main_part(
            &crop_label(cloud, model.class.id()),
            &MainPartParams { cell_m: CROP_CLUSTER_CELL_M, object_radius_m: 2.0 * model.mesh().radius() },
        );
        let crop_points = crop.len();
        let result = if self.upright {
            let up_cloud = Unit::new_normalize(t_world_cloud.inverse().rotation * Vector3::z());
            self.segicp.estimate_upright(&crop, model, previous, &up_cloud)
        } else {
            self.segicp.estimate(&crop, model, previous)
        };
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        match result {
            Ok(est) => ObjectEstimate {
                object: model.name.clone(),
                t_world_object: Ok(t_world_cloud * est.t_cloud_object),
                estimate: Some(est),
                crop_points,
                ms,
            },
            Err(e) => ObjectEstimate {
                object: model.name.clone(),
                t_world_object: Err(e.to_string()),
                estimate: None,
                crop_points,
                ms,
            },
        }
    }
}
