//! The joint calibration problem: observations, the parameter vector and pixel reprojection residuals
//! predicted through forward kinematics.
//!
//! A corner `p_target` seen by camera `c` at arm/head configuration `q` projects to
//! `π_c(T_c_tilt · T_tilt_flange(q) · T_flange_target · p_target)`, where `T_tilt_flange(q)` comes from the
//! robot model's forward kinematics at the *measured* (encoder) joint state, `π_c` is the pinhole +
//! Brown-Conrady model of camera `c`, `T_tilt_c` is the camera's mounting on the PTU tilt link and
//! `T_flange_target` the target's mounting on the iiwa flange.
//!
//! Parameter vector (34 entries): for the IR then the RGB camera `fx fy cx cy k1 k2 p1 p2` (px, px, px, px,
//! -, -, -, -), then three 6-vectors `(ω, v)` for `T_tilt_ir`, `T_tilt_rgb` and `T_flange_target`, each
//! a minimal SE(3) perturbation of its initial value: `T = T₀ · (Translation(v) · Rotation(exp ω))`
//! (ω a rotation vector in rad, v in m, both in the frame of the moving side).

use nalgebra::{DVector, Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
use robots::models::names;
use robots::{CameraModel, Distortion, KinematicTree, LinkId};
use serde::{Deserialize, Serialize};

use super::detect::{CornerObservation, MIN_CORNERS_PER_VIEW};
use super::error::CalibrationError;
use super::target::CharucoTarget;

/// Which Kinect camera saw a view.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum CameraId {
    /// The IR (depth) camera.
    Ir,
    /// The RGB camera.
    Rgb,
}

impl CameraId {
    /// Both cameras, IR first (the parameter order).
    pub const ALL: [CameraId; 2] = [CameraId::Ir, CameraId::Rgb];

    /// Index 0 (IR) or 1 (RGB).
    pub fn index(self) -> usize {
        match self {
            CameraId::Ir => 0,
            CameraId::Rgb => 1,
        }
    }

    /// `"ir"` or `"rgb"`.
    pub fn name(self) -> &'static str {
        match self {
            CameraId::Ir => "ir",
            CameraId::Rgb => "rgb",
        }
    }
}

/// The detections of one image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewObservation {
    /// Index of the robot configuration (into [`CalibrationData::q_measured`]) the image was taken at.
    pub pose: usize,
    /// Which camera took it.
    pub camera: CameraId,
    /// The detected corners.
    pub corners: Vec<CornerObservation>,
}

/// Everything the fit sees: the measured joint states and the detections.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CalibrationData {
    /// Measured (encoder) system configuration of each robot pose, in `robots::models` joint order.
    pub q_measured: Vec<Vec<f64>>,
    /// Detections, one per image that had the target.
    pub views: Vec<ViewObservation>,
    /// Images in which the target was not found (counted, not used).
    pub skipped_images: usize,
}

impl CalibrationData {
    /// A copy with seeded Gaussian noise of `sigma_px` per axis added to every corner (for studies of
    /// the fit at a given corner noise; Box-Muller on ChaCha8).
    pub fn with_corner_noise(&self, sigma_px: f64, seed: u64) -> CalibrationData {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut out = self.clone();
        if sigma_px <= 0.0 {
            return out;
        }
        for v in &mut out.views {
            for c in &mut v.corners {
                let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
                let u2: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let r = sigma_px * (-2.0 * u1.ln()).sqrt();
                c.px += Vector2::new(r * u2.cos(), r * u2.sin());
            }
        }
        out
    }
}

/// The unknowns: both cameras' intrinsics and distortion, their mountings and the target mounting.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationParams {
    /// IR camera model.
    pub ir: CameraModel,
    /// RGB camera model.
    pub rgb: CameraModel,
    /// `T_tilt_ir`: IR optical frame in the PTU tilt link (`head_tilt_link`).
    pub t_tilt_ir: Isometry3<f64>,
    /// `T_tilt_rgb`: RGB optical frame in the tilt link.
    pub t_tilt_rgb: Isometry3<f64>,
    /// `T_flange_target`: target frame in the iiwa flange frame (`iiwa_flange`).
    pub t_flange_target: Isometry3<f64>,
}

impl CalibrationParams {
    /// The camera model of `cam`.
    pub fn camera(&self, cam: CameraId) -> &CameraModel {
        match cam {
            CameraId::Ir => &self.ir,
            CameraId::Rgb => &self.rgb,
        }
    }

    /// `T_tilt_cam` of `cam`.
    pub fn t_tilt_camera(&self, cam: CameraId) -> &Isometry3<f64> {
        match cam {
            CameraId::Ir => &self.t_tilt_ir,
            CameraId::Rgb => &self.t_tilt_rgb,
        }
    }

    /// `T_ir_rgb`: the RGB optical frame in the IR optical frame.
    pub fn t_ir_rgb(&self) -> Isometry3<f64> {
        self.t_tilt_ir.inv_mul(&self.t_tilt_rgb)
    }
}

/// Number of entries of the parameter vector.
pub const NUM_PARAMS: usize = 34;
/// Offset of the first pose block (`T_tilt_ir`) in the parameter vector.
pub const POSE_OFFSET: usize = 16;

/// A minimal SE(3) perturbation: `(ω, v)` → `Translation(v) · Rotation(exp ω)`.
pub fn se3_delta(x: &[f64]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x[3], x[4], x[5]),
        UnitQuaternion::from_scaled_axis(Vector3::new(x[0], x[1], x[2])),
    )
}

/// The inverse of [`se3_delta`]: the 6-vector of `delta`.
pub fn se3_log(delta: &Isometry3<f64>) -> [f64; 6] {
    let w = delta.rotation.scaled_axis();
    let t = delta.translation.vector;
    [w.x, w.y, w.z, t.x, t.y, t.z]
}

fn camera_to_slice(c: &CameraModel, out: &mut [f64]) {
    let k = &c.intrinsics;
    let d = &c.distortion;
    out.copy_from_slice(&[k.fx, k.fy, k.cx, k.cy, d.k1, d.k2, d.p1, d.p2]);
}

fn camera_from_slice(template: &CameraModel, x: &[f64]) -> CameraModel {
    let mut c = *template;
    c.intrinsics.fx = x[0];
    c.intrinsics.fy = x[1];
    c.intrinsics.cx = x[2];
    c.intrinsics.cy = x[3];
    c.distortion = Distortion { k1: x[4], k2: x[5], p1: x[6], p2: x[7], k3: 0.0 };
    c
}

/// Maps between [`CalibrationParams`] and the parameter vector, around a reference (the initial guess).
#[derive(Clone, Debug)]
pub struct ParamLayout {
    /// The reference the pose blocks perturb.
    pub reference: CalibrationParams,
}

impl ParamLayout {
    /// The vector of `p` (pose blocks relative to the reference).
    pub fn to_vector(&self, p: &CalibrationParams) -> DVector<f64> {
        let mut x = DVector::zeros(NUM_PARAMS);
        camera_to_slice(&p.ir, &mut x.as_mut_slice()[0..8]);
        camera_to_slice(&p.rgb, &mut x.as_mut_slice()[8..16]);
        let poses = [
            (self.reference.t_tilt_ir, p.t_tilt_ir),
            (self.reference.t_tilt_rgb, p.t_tilt_rgb),
            (self.reference.t_flange_target, p.t_flange_target),
        ];
        for (b, (r, t)) in poses.iter().enumerate() {
            let d = se3_log(&r.inv_mul(t));
            x.as_mut_slice()[POSE_OFFSET + 6 * b..POSE_OFFSET + 6 * b + 6].copy_from_slice(&d);
        }
        x
    }

    /// The parameters of vector `x`.
    pub fn from_vector(&self, x: &[f64]) -> CalibrationParams {
        let r = &self.reference;
        CalibrationParams {
            ir: camera_from_slice(&r.ir, &x[0..8]),
            rgb: camera_from_slice(&r.rgb, &x[8..16]),
            t_tilt_ir: r.t_tilt_ir * se3_delta(&x[16..22]),
            t_tilt_rgb: r.t_tilt_rgb * se3_delta(&x[22..28]),
            t_flange_target: r.t_flange_target * se3_delta(&x[28..34]),
        }
    }
}

/// One image's corners, ready for residual evaluation.
#[derive(Clone, Debug)]
pub(crate) struct ViewBlock {
    pub(crate) camera: CameraId,
    /// `T_tilt_flange` at the measured configuration.
    pub(crate) t_tilt_flange: Isometry3<f64>,
    /// Corner positions in the target frame.
    pub(crate) points: Vec<Point3<f64>>,
    /// Measured pixels.
    pub(crate) measured: Vec<Vector2<f64>>,
    /// Per-corner weight (IRLS Huber weight, 0 = rejected outlier).
    pub(crate) weight: Vec<f64>,
}

/// Residual of a corner that projects behind the camera (px): large, finite, so the optimiser backs off.
const BEHIND_CAMERA_PX: f64 = 1e3;

/// The assembled problem: the blocks plus a parameter layout.
#[derive(Clone, Debug)]
pub struct ReprojectionProblem {
    pub(crate) layout: ParamLayout,
    pub(crate) blocks: Vec<ViewBlock>,
    pub(crate) num_residuals: usize,
}

impl ReprojectionProblem {
    /// Builds the problem: FK of every measured configuration, corner model points, unit weights. Views with
    /// fewer than [`MIN_CORNERS_PER_VIEW`] corners are dropped. Errors on a malformed configuration, unknown
    /// corner ids, or too little data for a camera.
    pub fn new(
        tree: &KinematicTree,
        target: &CharucoTarget,
        data: &CalibrationData,
        initial: CalibrationParams,
    ) -> Result<Self, CalibrationError> {
        let tilt =
            tree.link_id_or_err(names::HEAD_TILT).map_err(|e| CalibrationError::FitFailed(e.to_string()))?;
        let flange =
            tree.link_id_or_err(names::FLANGE).map_err(|e| CalibrationError::FitFailed(e.to_string()))?;
        let fk = |q: &[f64]| -> Result<Isometry3<f64>, CalibrationError> {
            if q.len() != tree.num_positions() || q.iter().any(|v| !v.is_finite()) {
                return Err(CalibrationError::NotEnoughData(format!(
                    "joint state has {} entries (need {} finite values)",
                    q.len(),
                    tree.num_positions()
                )));
            }
            Ok(relative(tree, q, tilt, flange))
        };
        let mut t_tilt_flange = Vec::with_capacity(data.q_measured.len());
        for q in &data.q_measured {
            t_tilt_flange.push(fk(q)?);
        }
        let mut blocks = Vec::new();
        let mut num_residuals = 0;
        for (vi, v) in data.views.iter().enumerate() {
            if v.corners.len() < MIN_CORNERS_PER_VIEW {
                continue;
            }
            let t = *t_tilt_flange.get(v.pose).ok_or_else(|| {
                CalibrationError::NotEnoughData(format!(
                    "view {vi} refers to pose {} of {}",
                    v.pose,
                    t_tilt_flange.len()
                ))
            })?;
            let mut points = Vec::with_capacity(v.corners.len());
            let mut measured = Vec::with_capacity(v.corners.len());
            for c in &v.corners {
                let p = target.corner(c.id).ok_or_else(|| {
                    CalibrationError::NotEnoughData(format!(
                        "view {vi}: corner id {} is not on the target",
                        c.id
                    ))
                })?;
                points.push(p);
                measured.push(c.px.coords);
            }
            num_residuals += 2 * points.len();
            let n = points.len();
            blocks.push(ViewBlock {
                camera: v.camera,
                t_tilt_flange: t,
                points,
                measured,
                weight: vec![1.0; n],
            });
        }
        for cam in CameraId::ALL {
            let n = blocks.iter().filter(|b| b.camera == cam).count();
            if n < 3 {
                return Err(CalibrationError::NotEnoughData(format!(
                    "{} camera has {n} usable views (need at least 3)",
                    cam.name()
                )));
            }
        }
        Ok(Self { layout: ParamLayout { reference: initial }, blocks, num_residuals })
    }

    /// Number of residuals (2 per corner, rejected corners included with zero weight).
    pub fn num_residuals(&self) -> usize {
        self.num_residuals
    }

    /// Weighted residual vector at parameter vector `x` (px).
    pub fn residuals(&self, x: &[f64]) -> DVector<f64> {
        let p = self.layout.from_vector(x);
        let mut r = DVector::zeros(self.num_residuals);
        let mut k = 0;
        for b in &self.blocks {
            let out = &mut r.as_mut_slice()[k..k + 2 * b.points.len()];
            block_residuals(&p, b, out, true);
            k += 2 * b.points.len();
        }
        r
    }

    /// Unweighted residual vectors (px) of every corner, per block, at parameters `p`.
    pub(crate) fn raw_residuals(&self, p: &CalibrationParams) -> Vec<Vec<Vector2<f64>>> {
        self.blocks
            .iter()
            .map(|b| {
                let mut out = vec![0.0; 2 * b.points.len()];
                block_residuals(p, b, &mut out, false);
                out.chunks(2).map(|c| Vector2::new(c[0], c[1])).collect()
            })
            .collect()
    }

    /// Central finite-difference Jacobian of [`ReprojectionProblem::residuals`] (num_residuals x 34).
    /// Each parameter moves only its own camera's blocks, so only those are re-evaluated.
    pub fn jacobian(&self, x: &[f64]) -> nalgebra::DMatrix<f64> {
        use rayon::prelude::*;
        let offsets: Vec<usize> = self
            .blocks
            .iter()
            .scan(0usize, |acc, b| {
                let o = *acc;
                *acc += 2 * b.points.len();
                Some(o)
            })
            .collect();
        let cols: Vec<Vec<f64>> = (0..NUM_PARAMS)
            .into_par_iter()
            .map(|j| {
                let h = step(j, x[j]);
                let mut xp = x.to_vec();
                let mut xm = x.to_vec();
                xp[j] += h;
                xm[j] -= h;
                let pp = self.layout.from_vector(&xp);
                let pm = self.layout.from_vector(&xm);
                let affects = |cam: CameraId| match j {
                    0..=7 | 16..=21 => cam == CameraId::Ir,
                    8..=15 | 22..=27 => cam == CameraId::Rgb,
                    _ => true,
                };
                let mut col = vec![0.0; self.num_residuals];
                let mut a = Vec::new();
                let mut b2 = Vec::new();
                for (b, &o) in self.blocks.iter().zip(&offsets) {
                    if !affects(b.camera) {
                        continue;
                    }
                    let n = 2 * b.points.len();
                    a.resize(n, 0.0);
                    b2.resize(n, 0.0);
                    block_residuals(&pp, b, &mut a, true);
                    block_residuals(&pm, b, &mut b2, true);
                    for i in 0..n {
                        col[o + i] = (a[i] - b2[i]) / (2.0 * h);
                    }
                }
                col
            })
            .collect();
        let mut jac = nalgebra::DMatrix::zeros(self.num_residuals, NUM_PARAMS);
        for (j, c) in cols.iter().enumerate() {
            jac.column_mut(j).copy_from_slice(c);
        }
        jac
    }
}

/// Finite-difference step of parameter `j` (value `v`): relative for focal lengths, absolute elsewhere.
fn step(j: usize, v: f64) -> f64 {
    if j < POSE_OFFSET && j % 8 < 4 {
        1e-4 * v.abs().max(1.0)
    } else {
        1e-6
    }
}

fn relative(tree: &KinematicTree, q: &[f64], from: LinkId, to: LinkId) -> Isometry3<f64> {
    tree.relative_pose(q, from, to)
}

/// Residuals (projected - measured, px) of one block at parameters `p`, optionally times √weight.
fn block_residuals(p: &CalibrationParams, b: &ViewBlock, out: &mut [f64], weighted: bool) {
    let cam = p.camera(b.camera);
    let t_cam_target = p.t_tilt_camera(b.camera).inv_mul(&(b.t_tilt_flange * p.t_flange_target));
    for (i, pt) in b.points.iter().enumerate() {
        let pc = t_cam_target * pt;
        let (rx, ry) = match cam.project(&pc) {
            Some(px) => (px.x - b.measured[i].x, px.y - b.measured[i].y),
            None => (BEHIND_CAMERA_PX, BEHIND_CAMERA_PX),
        };
        let w = if weighted { b.weight[i].sqrt() } else { 1.0 };
        out[2 * i] = w * rx;
        out[2 * i + 1] = w * ry;
    }
}
