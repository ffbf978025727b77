//! The JSON lines of the grasp and insertion experiments (`results.jsonl`): one per engine estimate (frame ×
//! method) and one per physical trial, each with the trial index `dsr merge` orders by, the seeds, the package
//! version, timings and which stages were real and which oracle.

use nalgebra::Isometry3;
use perception::registration::{pose_error, PoseError, Symmetry};
use robots::sensor::PoseRecord;
use serde::{Deserialize, Serialize};

use crate::pipeline::estimate::{CalibrationSource, LabelSource, Method};
use crate::pipeline::sweep::StageTimes;

use super::setup::EngineFrameEstimate;

/// One line of `results.jsonl`, tagged by `"record"`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "record", rename_all = "snake_case")]
// Lines are read and written a few thousand at a time: the variants' size difference does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Line {
    /// An engine pose estimate.
    Estimate(EstimateLine),
    /// A physical trial.
    Trial(TrialLine),
}

impl Line {
    /// Parses JSON lines, naming the line that is malformed.
    pub fn parse_all(lines: &[String]) -> anyhow::Result<Vec<Line>> {
        lines
            .iter()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(i, l)| {
                serde_json::from_str(l).map_err(|e| anyhow::anyhow!("results.jsonl line {}: {e}", i + 1))
            })
            .collect()
    }
}

/// Which stages of the pipeline were real and which oracle, for one record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stages {
    /// Labels: `cnn` (real) or `oracle` (the simulator's label images).
    pub labels: LabelSource,
    /// Camera parameters: `calibrated` (real), `nominal` or `oracle`.
    pub calibration: CalibrationSource,
    /// The object pose the planner got: `estimated` (from perception) or `oracle` (the true pose).
    pub pose: PoseSource,
    /// The physics engine that executed a trial (`rapier`), absent for estimates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub physics: Option<String>,
}

/// Where a planner's object pose came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseSource {
    /// Perception's estimate.
    Estimated,
    /// The simulator's true pose (the ceiling).
    Oracle,
}

/// One engine estimate of one method in one frame of one look.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EstimateLine {
    /// `exp2` or `exp3`.
    pub experiment: String,
    /// Trial index (the engine placement's index; what shards select).
    pub trial: usize,
    /// Look number at this placement (0 in exp2; the insertion number in exp3).
    pub look: usize,
    /// Frame number within the look.
    pub frame: usize,
    /// Registration method.
    pub method: Method,
    /// Whether this is the look's final estimate (the one a trial plans from).
    pub final_estimate: bool,
    /// Scene name.
    pub scene: String,
    /// Experiment seed.
    pub seed: u64,
    /// Scene instance seed of the placement.
    pub scene_seed: u64,
    /// Sensor noise seed of the look.
    pub noise_seed: u64,
    /// Real vs oracle stages.
    pub stages: Stages,
    /// Estimated `T_world_engine`, when there is one.
    pub estimate: Option<PoseRecord>,
    /// The estimate as x, y, z (m), roll, pitch, yaw (rad).
    pub xyz_rpy: Option<[f64; 6]>,
    /// The true pose as x, y, z (m), roll, pitch, yaw (rad).
    pub truth_xyz_rpy: [f64; 6],
    /// Error against the truth.
    pub error: Option<PoseError>,
    /// Why there is no estimate.
    pub failure: Option<String>,
    /// Points in the engine crop.
    pub crop_points: usize,
    /// Registration wall time (crop + SegICP), ms.
    pub ms: f64,
    /// The frame's stage timings, ms (render is the simulator's cost).
    pub times: StageTimes,
    /// Capture time of the frame within the look, s.
    pub time_s: f64,
    /// Surfels in the fused map after the frame.
    pub surfels: usize,
    /// IoU of the CNN's engine pixels with the true ones (CNN labels only).
    pub engine_iou: Option<f64>,
    /// Package version.
    pub version: String,
}

/// One physical trial (cap grasp or funnel insertion) planned from one pose.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrialLine {
    /// `exp2` or `exp3`.
    pub experiment: String,
    /// Trial index (the engine placement's index).
    pub trial: usize,
    /// Look / attempt number at this placement.
    pub look: usize,
    /// `cap_grasp` or `funnel_insertion`.
    pub task: String,
    /// `segicp`, `segicp-dsr` or `oracle`.
    pub pose_source: String,
    /// Real vs oracle stages (labels and calibration are those of the run; the pose says if it was oracle).
    pub stages: Stages,
    /// Scene instance seed of the placement.
    pub scene_seed: u64,
    /// Experiment seed.
    pub seed: u64,
    /// Error of the pose the plan used, against the truth (zero for the oracle).
    pub pose_error: Option<PoseError>,
    /// Whether physics ran (false: no estimate to plan from, or the planner found no plan).
    pub executed: bool,
    /// Success, scored from the physics state.
    pub success: bool,
    /// Named failure mode, planning error, or why it did not run.
    pub failure: Option<String>,
    /// The trial's own result (planning and physics details).
    pub detail: serde_json::Value,
    /// Simulated seconds.
    pub sim_s: f64,
    /// Wall time of planning + physics, s.
    pub wall_s: f64,
    /// Package version.
    pub version: String,
}

/// What identifies a physical trial's line.
pub struct TrialKey<'a> {
    /// `exp2` or `exp3`.
    pub experiment: &'a str,
    /// Trial (placement) index.
    pub trial: usize,
    /// Look / attempt number at this placement.
    pub look: usize,
    /// `cap_grasp` or `funnel_insertion`.
    pub task: &'a str,
    /// `segicp`, `segicp-dsr` or `oracle`.
    pub source: &'a str,
    /// Scene instance seed of the placement.
    pub scene_seed: u64,
    /// Experiment seed.
    pub seed: u64,
}

/// What a physical trial reports back to its line.
pub struct TrialRun {
    /// A plan was found and physics ran.
    pub planned: bool,
    /// Success, scored from the physics state.
    pub success: bool,
    /// Named failure mode or planning error.
    pub failure: Option<String>,
    /// Simulated seconds.
    pub sim_s: f64,
    /// Wall time of planning + physics, s.
    pub wall_s: f64,
    /// The trial's own result, as JSON.
    pub detail: serde_json::Value,
}

/// The three pose sources a placement's trials run from: each method's final `T_world_engine` (estimated;
/// `None` when it found none) and the true pose (oracle, the ceiling).
pub fn trial_sources(
    final_single: Option<Isometry3<f64>>,
    final_fused: Option<Isometry3<f64>>,
    t_true: &Isometry3<f64>,
) -> [(&'static str, Option<Isometry3<f64>>, PoseSource); 3] {
    [
        (method_key(Method::SegIcp), final_single, PoseSource::Estimated),
        (method_key(Method::SegIcpDsr), final_fused, PoseSource::Estimated),
        ("oracle", Some(*t_true), PoseSource::Oracle),
    ]
}

/// The line of one physical trial planned from `pose` (`T_world_engine`; with `None`, a "no engine estimate"
/// line that did not run). `run` plans and executes it; its error becomes the line's failure.
pub fn trial_line(
    key: &TrialKey<'_>,
    stages: Stages,
    pose: Option<Isometry3<f64>>,
    t_true: &Isometry3<f64>,
    run: impl FnOnce(&Isometry3<f64>) -> anyhow::Result<TrialRun>,
) -> TrialLine {
    let mut line = TrialLine {
        experiment: key.experiment.into(),
        trial: key.trial,
        look: key.look,
        task: key.task.into(),
        pose_source: key.source.into(),
        stages,
        scene_seed: key.scene_seed,
        seed: key.seed,
        pose_error: pose.map(|t| pose_error(&t, t_true, &Symmetry::None)),
        executed: false,
        success: false,
        failure: None,
        detail: serde_json::Value::Null,
        sim_s: 0.0,
        wall_s: 0.0,
        version: env!("CARGO_PKG_VERSION").into(),
    };
    let Some(pose) = pose else {
        line.failure = Some("no engine estimate".into());
        return line;
    };
    match run(&pose) {
        Ok(r) => {
            line.executed = r.planned;
            line.success = r.success;
            line.failure = r.failure;
            line.sim_s = r.sim_s;
            line.wall_s = r.wall_s;
            line.detail = r.detail;
        }
        Err(e) => {
            tracing::warn!(
                trial = key.trial,
                look = key.look,
                source = key.source,
                "{} failed to run: {e:#}",
                key.task
            );
            line.failure = Some(format!("error: {e:#}"));
        }
    }
    line
}

/// The outcome of the latest trial line of (`trial`, `look`, `source`), if any.
pub fn trial_outcome(lines: &[Line], trial: usize, look: usize, source: &str) -> Option<bool> {
    lines.iter().rev().find_map(|l| match l {
        Line::Trial(t) if t.trial == trial && t.look == look && t.pose_source == source => Some(t.success),
        _ => None,
    })
}

/// The pose-source name of a method in trial lines.
pub fn method_key(m: Method) -> &'static str {
    match m {
        Method::SegIcp => "segicp",
        Method::SegIcpDsr => "segicp-dsr",
    }
}

/// The display name of a trial line's pose source.
pub fn source_name(key: &str) -> &str {
    match key {
        "segicp" => "SegICP",
        "segicp-dsr" => "SegICP-DSR",
        "oracle" => "oracle (true pose)",
        other => other,
    }
}

/// Builds the estimate line of `e`.
#[allow(clippy::too_many_arguments)]
pub fn estimate_line(
    experiment: &str,
    trial: usize,
    look: usize,
    e: &EngineFrameEstimate,
    final_estimate: bool,
    scene: &str,
    seed: u64,
    scene_seed: u64,
    noise_seed: u64,
    labels: LabelSource,
    calibration: CalibrationSource,
    truth: [f64; 6],
) -> EstimateLine {
    EstimateLine {
        experiment: experiment.into(),
        trial,
        look,
        frame: e.frame,
        method: e.method,
        final_estimate,
        scene: scene.into(),
        seed,
        scene_seed,
        noise_seed,
        stages: Stages { labels, calibration, pose: PoseSource::Estimated, physics: None },
        estimate: e.estimate.t_world_object.as_ref().ok().map(PoseRecord::from),
        xyz_rpy: super::setup::estimate_xyz_rpy(&e.estimate),
        truth_xyz_rpy: truth,
        error: e.error,
        failure: e.estimate.t_world_object.as_ref().err().cloned(),
        crop_points: e.estimate.crop_points,
        ms: e.estimate.ms,
        times: e.times,
        time_s: e.time_s,
        surfels: e.surfels,
        engine_iou: e.engine_iou,
        version: env!("CARGO_PKG_VERSION").into(),
    }
}

/// `cnn` or `oracle`.
pub fn label_name(l: LabelSource) -> &'static str {
    match l {
        LabelSource::Cnn => "cnn",
        LabelSource::Oracle => "oracle",
    }
}

/// Which stages of a run were real and which oracle, in words, for a report (`task`: e.g. "cap grasps").
pub fn stages_text(labels: LabelSource, calibration: CalibrationSource, task: &str) -> String {
    format!(
        "Stages: rendering and sensor noise simulated (Kinect1 model); labels {} ({}); camera parameters {} ({}); \
         the engine pose of the SegICP and SegICP-DSR rows estimated by perception, of the oracle row the \
         simulator's truth; {task} planned by the planning crate from that pose, executed and scored in rapier \
         physics on the true scene.",
        label_name(labels),
        if labels == LabelSource::Cnn { "real: the segmentation CNN" } else { "ORACLE: the simulator's label images" },
        calibration.name(),
        match calibration {
            CalibrationSource::Calibrated => "real: fitted from target images by the calibration pipeline",
            CalibrationSource::Nominal => "uncalibrated data-sheet values",
            CalibrationSource::Oracle => "ORACLE: the simulator's true device",
        }
    )
}

/// How the run registered, in words, for a report: the upright prior or SegICP's 6 DoF.
pub fn registration_text(upright: bool) -> &'static str {
    if upright {
        "Registration: with the upright prior (`--upright`): each object held with its +z along the world's up \
         (from the kinematics and the believed camera pose) and only its heading and position fitted, 4 DoF, for \
         both methods."
    } else {
        "Registration: SegICP as published, 6 DoF (`--upright` adds the upright prior)."
    }
}

/// The error of a line's estimate at the engine's fill port, mm ([`super::pose_stats::port_error_mm`]).
pub fn line_port_error_mm(e: &EstimateLine) -> Option<f64> {
    let t = e.estimate.as_ref()?.to_isometry()?;
    Some(super::pose_stats::port_error_mm(&t, &super::pose_stats::from_xyz_rpy(&e.truth_xyz_rpy)))
}
