//! The automatic pose set: head and arm configurations that show the target to both Kinect cameras at
//! depths 0.6-1.5 m, spread over the image, with tilted views.
//!
//! For each pose a head state is drawn, then a desired target pose in the IR camera frame (a pixel for the
//! plate centre, a depth, a tilt of the plate normal away from the viewing ray, a roll); the flange pose
//! that puts the *designed* target mount there is solved by damped least squares on the robot Jacobian
//! from several seeded starts. Poses are kept when the solution is within the joint limits and at least
//! `min_visible_fraction` of the plate's sample points are inside both (true) images, facing the camera.

use nalgebra::{DMatrix, DVector, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robots::models::{names, SystemModel};
use robots::KinematicTree;

use super::truth::CalibTruth;
use super::CalibSceneError;

/// Settings of [`plan_pose_set`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseSetOptions {
    /// Number of poses wanted.
    pub count: usize,
    /// Seed of every random choice.
    pub seed: u64,
    /// Depth of the plate centre along the IR optical axis (m).
    pub depth_range_m: (f64, f64),
    /// Largest angle between the plate normal and the viewing ray (rad).
    pub max_tilt_rad: f64,
    /// Head pan range (rad).
    pub pan_range_rad: (f64, f64),
    /// Head tilt range (rad; negative looks down).
    pub tilt_range_rad: (f64, f64),
    /// Fraction of the plate's sample points that must be in both images.
    pub min_visible_fraction: f64,
    /// Give up after this many attempts per wanted pose.
    pub attempts_per_pose: usize,
}

impl Default for PoseSetOptions {
    fn default() -> Self {
        Self {
            count: 60,
            seed: 1,
            depth_range_m: (0.6, 1.5),
            max_tilt_rad: 45f64.to_radians(),
            pan_range_rad: (-0.5, 0.2),
            tilt_range_rad: (-0.7, -0.2),
            min_visible_fraction: 0.6,
            attempts_per_pose: 400,
        }
    }
}

/// One planned pose.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibPose {
    /// True system configuration (`robots::models` joint order).
    pub q: Vec<f64>,
    /// Depth of the plate centre in the true IR camera (m).
    pub depth_m: f64,
    /// Angle between the plate normal and the IR viewing ray (rad).
    pub tilt_rad: f64,
}

/// Damped-least-squares IK of the flange to `t_root_flange` over the arm joints, from `q` (modified in
/// place). Returns the final position (m) and rotation (rad) errors.
pub fn solve_flange_ik(
    tree: &KinematicTree,
    q: &mut [f64],
    t_root_flange: &Isometry3<f64>,
    iterations: usize,
) -> (f64, f64) {
    let Some(flange) = tree.link_id(names::FLANGE) else { return (f64::INFINITY, f64::INFINITY) };
    let arm = SystemModel::arm_joint_range();
    let limits = tree.joint_limits();
    let lambda2 = 1e-4;
    let mut err = (f64::INFINITY, f64::INFINITY);
    for _ in 0..iterations {
        let t = tree.link_pose(q, flange);
        let dp = t_root_flange.translation.vector - t.translation.vector;
        let dr = (t_root_flange.rotation * t.rotation.inverse()).scaled_axis();
        err = (dp.norm(), dr.norm());
        if err.0 < 1e-5 && err.1 < 1e-5 {
            break;
        }
        let j = tree.jacobian(q, flange, &Point3::origin());
        let ja = j.columns(arm.start, arm.len()).into_owned();
        let e = DVector::from_column_slice(&[dp.x, dp.y, dp.z, dr.x, dr.y, dr.z]);
        let jjt = &ja * ja.transpose() + DMatrix::identity(6, 6) * lambda2;
        let Some(inv) = jjt.try_inverse() else { break };
        let mut dq = ja.transpose() * inv * e;
        let n = dq.amax();
        if n > 0.3 {
            dq *= 0.3 / n;
        }
        for (k, i) in arm.clone().enumerate() {
            q[i] = (q[i] + dq[k]).clamp(limits[i].lower, limits[i].upper);
        }
    }
    err
}

fn visible_fraction(
    truth: &CalibTruth,
    t_root_ir: &Isometry3<f64>,
    t_root_rgb: &Isometry3<f64>,
    t_root_target: &Isometry3<f64>,
    samples: &[Point3<f64>],
) -> f64 {
    let mut inside = 0;
    for p in samples {
        let w = t_root_target * p;
        let ok = [(t_root_ir, &truth.rig.ir), (t_root_rgb, &truth.rig.rgb)].iter().all(|(t, cam)| {
            let pc = t.inverse_transform_point(&w);
            cam.project(&pc).is_some_and(|px| {
                let m = 4.0;
                px.x > m
                    && px.y > m
                    && px.x < cam.width() as f64 - 1.0 - m
                    && px.y < cam.height() as f64 - 1.0 - m
            })
        });
        if ok {
            inside += 1;
        }
    }
    inside as f64 / samples.len().max(1) as f64
}

/// Plans `opts.count` poses. `outline` is the plate outline in the target frame; `t_flange_target_design`
/// the mount the planner assumes (the true mount, unknown to calibration, is what the images show).
pub fn plan_pose_set(
    tree: &KinematicTree,
    truth: &CalibTruth,
    t_flange_target_design: &Isometry3<f64>,
    outline: &[Point3<f64>; 4],
    opts: &PoseSetOptions,
) -> Result<Vec<CalibPose>, CalibSceneError> {
    if tree.num_positions() != SystemModel::NUM_POSITIONS {
        return Err(CalibSceneError::Model(format!(
            "expected the system model ({} joints), got {}",
            SystemModel::NUM_POSITIONS,
            tree.num_positions()
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let centre = Point3::from((outline[0].coords + outline[2].coords) * 0.5);
    // A 5 x 5 grid over the plate for the visibility test.
    let mut samples = Vec::new();
    for i in 0..5 {
        for j in 0..5 {
            let (a, b) = (i as f64 / 4.0, j as f64 / 4.0);
            let top = outline[0].coords * (1.0 - a) + outline[1].coords * a;
            let bottom = outline[3].coords * (1.0 - a) + outline[2].coords * a;
            samples.push(Point3::from(top * (1.0 - b) + bottom * b));
        }
    }
    let cam = truth.rig.ir;
    let limits = tree.joint_limits();
    let [pan_i, tilt_i] = SystemModel::head_joint_indices();
    let mut out = Vec::with_capacity(opts.count);
    let max_attempts = opts.count * opts.attempts_per_pose.max(1);
    let mut attempts = 0;
    while out.len() < opts.count && attempts < max_attempts {
        attempts += 1;
        let mut q = tree.mid_q();
        q[pan_i] = rng.random_range(opts.pan_range_rad.0..=opts.pan_range_rad.1);
        q[tilt_i] = rng.random_range(opts.tilt_range_rad.0..=opts.tilt_range_rad.1);
        let t_root_ir = truth.t_root_camera(tree, &q, false)?;
        let u = rng.random_range(0.1..0.9) * cam.width() as f64;
        let v = rng.random_range(0.1..0.9) * cam.height() as f64;
        let depth = rng.random_range(opts.depth_range_m.0..=opts.depth_range_m.1);
        let p_centre = cam.unproject(nalgebra::Point2::new(u, v), depth);
        // Plate orientation in the camera: z (into the plate) along the viewing ray, tilted and rolled.
        let ray = p_centre.coords.normalize();
        let base = UnitQuaternion::rotation_between(&Vector3::z(), &ray).unwrap_or_default();
        let tilt = rng.random_range(0.0..opts.max_tilt_rad);
        let tilt_dir = rng.random_range(0.0..std::f64::consts::TAU);
        let roll = rng.random_range(-0.6..0.6);
        let r_tilt = UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::new(tilt_dir.cos(), tilt_dir.sin(), 0.0)),
            tilt,
        );
        let r_cam_target = base * r_tilt * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
        let t_cam_target = Isometry3::from_parts(
            Translation3::from(p_centre.coords - r_cam_target * centre.coords),
            r_cam_target,
        );
        let t_root_flange = t_root_ir * t_cam_target * t_flange_target_design.inverse();
        // Several seeded starts around the mid configuration.
        let mut best: Option<(Vec<f64>, f64)> = None;
        for _ in 0..4 {
            let mut qs = q.clone();
            for i in SystemModel::arm_joint_range() {
                let span = (limits[i].upper - limits[i].lower).min(6.0);
                qs[i] =
                    (qs[i] + rng.random_range(-0.35..0.35) * span).clamp(limits[i].lower, limits[i].upper);
            }
            let (ep, er) = solve_flange_ik(tree, &mut qs, &t_root_flange, 150);
            let score = ep + 0.2 * er;
            if ep < 0.01 && er < 0.05 && best.as_ref().is_none_or(|b| score < b.1) {
                best = Some((qs, score));
            }
            if best.is_some() {
                break;
            }
        }
        let Some((qs, _)) = best else { continue };
        let t_root_rgb = truth.t_root_camera(tree, &qs, true)?;
        let t_root_target = truth.t_root_target(tree, &qs)?;
        if visible_fraction(truth, &t_root_ir, &t_root_rgb, &t_root_target, &samples)
            < opts.min_visible_fraction
        {
            continue;
        }
        // The printed face must face the camera: the plate's -z towards the camera.
        let pc = t_root_ir.inverse() * t_root_target;
        let c_cam = pc * centre;
        let normal_out = -(pc.rotation * Vector3::z());
        let cosang = normal_out.dot(&(-c_cam.coords.normalize()));
        if cosang < (75f64).to_radians().cos() {
            continue;
        }
        out.push(CalibPose { q: qs, depth_m: c_cam.z, tilt_rad: cosang.clamp(-1.0, 1.0).acos() });
    }
    if out.len() < opts.count {
        return Err(CalibSceneError::Poses(format!(
            "found {} of {} poses in {attempts} attempts",
            out.len(),
            opts.count
        )));
    }
    Ok(out)
}
