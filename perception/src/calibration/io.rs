//! The calibration file (TOML) that `dsr estimate`, `dsr fuse` and the experiments read.
//!
//! ```toml
//! format = 1
//! device = "sim-kinect1-device-0"   # optional: which unit this calibrates
//! head_link = "head_tilt_link"
//! flange_link = "iiwa_flange"
//! [ir.intrinsics]      # width height fx fy cx cy (px)
//! [ir.distortion]      # k1 k2 p1 p2 k3
//! [rgb.intrinsics] / [rgb.distortion]
//! [t_head_ir]          # translation_m = [x, y, z], quaternion_xyzw = [x, y, z, w]
//! [t_head_rgb] / [t_ir_rgb] / [t_flange_target]
//! [residuals.ir] / [residuals.rgb] / [residuals]
//! [target]             # the ChArUco board used
//! ```
//!
//! Loading errors name the file and the field (and the line, from the TOML parser).

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use robots::{CameraModel, Kinect1Rig, KinematicTree};
use serde::{Deserialize, Serialize};

use super::error::CalibrationError;
use super::problem::{CalibrationParams, CameraId};
use super::solver::{FitReport, ResidualStats};
use super::target::CharucoTarget;

/// Version of the file layout written by this code.
pub const FORMAT_VERSION: u32 = 1;

/// A rigid transform as written in the file.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseToml {
    /// Translation (m).
    pub translation_m: [f64; 3],
    /// Rotation as a unit quaternion, `[x, y, z, w]`.
    pub quaternion_xyzw: [f64; 4],
}

impl From<&Isometry3<f64>> for PoseToml {
    fn from(t: &Isometry3<f64>) -> Self {
        let q = t.rotation.quaternion();
        let v = t.translation.vector;
        Self { translation_m: [v.x, v.y, v.z], quaternion_xyzw: [q.i, q.j, q.k, q.w] }
    }
}

impl PoseToml {
    /// The isometry; errors (naming `field`) on non-finite values or a quaternion far from unit length.
    pub fn to_isometry(&self, path: &Path, field: &str) -> Result<Isometry3<f64>, CalibrationError> {
        let bad = |message: String| CalibrationError::BadValue {
            path: path.to_path_buf(),
            field: field.to_string(),
            message,
        };
        if self.translation_m.iter().chain(&self.quaternion_xyzw).any(|v| !v.is_finite()) {
            return Err(bad("non-finite value".into()));
        }
        let [x, y, z, w] = self.quaternion_xyzw;
        let q = Quaternion::new(w, x, y, z);
        if (q.norm() - 1.0).abs() > 1e-3 {
            return Err(bad(format!("quaternion_xyzw has norm {:.6}, expected 1", q.norm())));
        }
        let [tx, ty, tz] = self.translation_m;
        Ok(Isometry3::from_parts(Translation3::new(tx, ty, tz), UnitQuaternion::from_quaternion(q)))
    }
}

/// Residual statistics and fit facts written with the calibration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResidualsToml {
    /// IR camera residuals.
    pub ir: ResidualStats,
    /// RGB camera residuals.
    pub rgb: ResidualStats,
    /// RMS residual at the initial (nominal) guess (px).
    pub initial_rms_px: f64,
    /// Optimiser used (`LevenbergMarquardt` or `Lbfgsb`).
    pub optimizer: String,
    /// Whether the optimiser reported convergence.
    pub converged: bool,
    /// Images in which no target was found.
    pub skipped_images: usize,
}

/// The calibration: both cameras, their mounting on the head tilt link, the target mount and residuals.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationFile {
    /// Layout version ([`FORMAT_VERSION`]).
    pub format: u32,
    /// Which unit was calibrated (a serial number; the simulator writes `sim-kinect1-device-<seed>`), so a
    /// cached file is never applied to another device. Optional in the file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device: Option<String>,
    /// Link the camera mountings are relative to (`head_tilt_link`).
    pub head_link: String,
    /// Link the target mount is relative to (`iiwa_flange`).
    pub flange_link: String,
    /// Calibrated IR (depth) camera.
    pub ir: CameraModel,
    /// Calibrated RGB camera.
    pub rgb: CameraModel,
    /// `T_head_ir`: IR optical frame in the head tilt link.
    pub t_head_ir: PoseToml,
    /// `T_head_rgb`: RGB optical frame in the head tilt link.
    pub t_head_rgb: PoseToml,
    /// `T_ir_rgb`: RGB optical frame in the IR optical frame (derived from the two above, for convenience).
    pub t_ir_rgb: PoseToml,
    /// `T_flange_target`: the calibration target on the flange.
    pub t_flange_target: PoseToml,
    /// Fit quality.
    pub residuals: ResidualsToml,
    /// The target that was used.
    pub target: CharucoTarget,
}

/// A loaded, validated calibration in typed form.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The estimated parameters.
    pub params: CalibrationParams,
    /// The file contents as read.
    pub file: CalibrationFile,
}

impl CalibrationFile {
    /// Builds the file contents from a fit.
    pub fn from_fit(params: &CalibrationParams, report: &FitReport, target: &CharucoTarget) -> Self {
        Self {
            format: FORMAT_VERSION,
            device: None,
            head_link: robots::models::names::HEAD_TILT.into(),
            flange_link: robots::models::names::FLANGE.into(),
            ir: params.ir,
            rgb: params.rgb,
            t_head_ir: (&params.t_tilt_ir).into(),
            t_head_rgb: (&params.t_tilt_rgb).into(),
            t_ir_rgb: (&params.t_ir_rgb()).into(),
            t_flange_target: (&params.t_flange_target).into(),
            residuals: ResidualsToml {
                ir: report.stats[0],
                rgb: report.stats[1],
                initial_rms_px: report.initial_rms_px,
                optimizer: format!("{:?}", report.optimizer),
                converged: report.converged,
                skipped_images: report.skipped_images,
            },
            target: target.clone(),
        }
    }

    /// The same contents labelled as the calibration of unit `device`.
    pub fn with_device(mut self, device: &str) -> Self {
        self.device = Some(device.to_string());
        self
    }

    /// Writes the file.
    pub fn save(&self, path: &Path) -> Result<(), CalibrationError> {
        let text = toml::to_string_pretty(self)
            .map_err(|e| CalibrationError::File { path: path.to_path_buf(), message: e.to_string() })?;
        std::fs::write(path, text).map_err(|source| CalibrationError::Io { path: path.to_path_buf(), source })
    }

    /// Parses TOML text (`path` labels errors).
    pub fn parse(text: &str, path: &Path) -> Result<Calibration, CalibrationError> {
        let file: CalibrationFile = toml::from_str(text)
            .map_err(|e| CalibrationError::File { path: path.to_path_buf(), message: e.to_string() })?;
        file.validate(path)
    }

    /// Reads and validates a calibration file.
    pub fn load(path: &Path) -> Result<Calibration, CalibrationError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| CalibrationError::Io { path: path.to_path_buf(), source })?;
        Self::parse(&text, path)
    }

    fn validate(self, path: &Path) -> Result<Calibration, CalibrationError> {
        let bad = |field: &str, message: String| CalibrationError::BadValue {
            path: path.to_path_buf(),
            field: field.to_string(),
            message,
        };
        if self.format != FORMAT_VERSION {
            return Err(bad(
                "format",
                format!("version {} is not supported (expected {FORMAT_VERSION})", self.format),
            ));
        }
        for (name, c) in [("ir", &self.ir), ("rgb", &self.rgb)] {
            let k = &c.intrinsics;
            if k.width == 0 || k.height == 0 {
                return Err(bad(&format!("{name}.intrinsics.width"), "image size must be positive".into()));
            }
            for (f, v) in [("fx", k.fx), ("fy", k.fy)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(bad(
                        &format!("{name}.intrinsics.{f}"),
                        format!("must be a positive focal length, got {v}"),
                    ));
                }
            }
            for (f, v) in [("cx", k.cx), ("cy", k.cy)] {
                if !v.is_finite() {
                    return Err(bad(&format!("{name}.intrinsics.{f}"), "non-finite".into()));
                }
            }
            let d = &c.distortion;
            for (f, v) in [("k1", d.k1), ("k2", d.k2), ("p1", d.p1), ("p2", d.p2), ("k3", d.k3)] {
                if !v.is_finite() {
                    return Err(bad(&format!("{name}.distortion.{f}"), "non-finite".into()));
                }
            }
        }
        let params = CalibrationParams {
            ir: self.ir,
            rgb: self.rgb,
            t_tilt_ir: self.t_head_ir.to_isometry(path, "t_head_ir")?,
            t_tilt_rgb: self.t_head_rgb.to_isometry(path, "t_head_rgb")?,
            t_flange_target: self.t_flange_target.to_isometry(path, "t_flange_target")?,
        };
        self.t_ir_rgb.to_isometry(path, "t_ir_rgb")?;
        Ok(Calibration { params, file: self })
    }
}

impl Calibration {
    /// Checks that this calibration is of unit `device` (`path` names the file in the error); a file without
    /// a `device` field is rejected too, since nothing says which unit it belongs to.
    pub fn expect_device(&self, device: &str, path: &Path) -> Result<(), CalibrationError> {
        match &self.file.device {
            Some(d) if d == device => Ok(()),
            found => Err(CalibrationError::BadValue {
                path: path.to_path_buf(),
                field: "device".into(),
                message: format!(
                    "this calibration is of device {}, not {device}",
                    found.as_deref().map(|d| format!("`{d}`")).unwrap_or_else(|| "(unnamed)".into())
                ),
            }),
        }
    }

    /// `rig` with the calibrated cameras and IR-to-RGB pose (projector and range kept).
    pub fn apply_to_rig(&self, rig: &Kinect1Rig) -> Kinect1Rig {
        Kinect1Rig { ir: self.params.ir, rgb: self.params.rgb, t_ir_rgb: self.params.t_ir_rgb(), ..*rig }
    }

    /// `T_root_camera` of `cam` at system configuration `q` through the tree's head tilt link (the root is
    /// the tree's root, `torso_base` for `robots::models::system()`). Errors if the tree has no head link.
    pub fn t_root_camera(
        &self,
        tree: &KinematicTree,
        q: &[f64],
        cam: CameraId,
    ) -> Result<Isometry3<f64>, CalibrationError> {
        let head = tree
            .link_id_or_err(&self.file.head_link)
            .map_err(|e| CalibrationError::NotEnoughData(e.to_string()))?;
        Ok(tree.link_pose(q, head) * self.params.t_tilt_camera(cam))
    }
}
