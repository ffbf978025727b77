//! Spread of a set of pose estimates of one object: per-axis range and standard deviation of x, y, z, roll,
//! pitch, yaw (a time history, experiment 2) and the combined translation / rotation σ of repeated
//! independent estimates (experiment 3).

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Axis names of [`xyz_rpy`], in order.
pub const AXES: [&str; 6] = ["x", "y", "z", "roll", "pitch", "yaw"];

/// `T_world_object` as (x, y, z) metres and (roll, pitch, yaw) radians (rotations about the fixed world x, y,
/// z axes, applied in that order: R = Rz(yaw) Ry(pitch) Rx(roll)).
pub fn xyz_rpy(t: &Isometry3<f64>) -> [f64; 6] {
    let (r, p, y) = t.rotation.euler_angles();
    let v = t.translation.vector;
    [v.x, v.y, v.z, r, p, y]
}

/// The pose of [`xyz_rpy`] values (m, rad) back as `T_world_object`.
pub fn from_xyz_rpy(v: &[f64; 6]) -> Isometry3<f64> {
    Isometry3::from_parts(
        nalgebra::Translation3::new(v[0], v[1], v[2]),
        UnitQuaternion::from_euler_angles(v[3], v[4], v[5]),
    )
}

/// Distance between where an estimated and the true engine pose put the fill port's rim centre (where the
/// cap sits and the funnel tip goes), mm: the error that matters to the grasp and the insertion, rotation
/// error included through the port's 0.22 m lever arm from the engine origin.
pub fn port_error_mm(t_world_engine_estimate: &Isometry3<f64>, t_world_engine_true: &Isometry3<f64>) -> f64 {
    let port = scenes::objects::engine::t_engine_port();
    let a = (t_world_engine_estimate * port).translation.vector;
    let b = (t_world_engine_true * port).translation.vector;
    (a - b).norm() * 1e3
}

/// `a - b` per axis, angles wrapped into (−π, π].
pub fn xyz_rpy_delta(a: &[f64; 6], b: &[f64; 6]) -> [f64; 6] {
    let mut d = [0.0; 6];
    for k in 0..6 {
        d[k] = a[k] - b[k];
        if k >= 3 {
            d[k] = wrap(d[k]);
        }
    }
    d
}

fn wrap(a: f64) -> f64 {
    let mut a = a % std::f64::consts::TAU;
    if a > std::f64::consts::PI {
        a -= std::f64::consts::TAU;
    } else if a <= -std::f64::consts::PI {
        a += std::f64::consts::TAU;
    }
    a
}

/// Per-axis range (max − min) and population standard deviation of a set of poses, in display units: x, y, z
/// in millimetres, roll, pitch, yaw in degrees.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AxisSpread {
    /// Poses in the set.
    pub n: usize,
    /// Range per axis (mm, mm, mm, °, °, °).
    pub range: [f64; 6],
    /// Standard deviation per axis (mm, mm, mm, °, °, °).
    pub std: [f64; 6],
}

impl AxisSpread {
    /// The spread of `poses` given as [`xyz_rpy`] (m, rad). Angles are taken relative to the first pose (wrapped),
    /// so a yaw near ±π does not look like a 360° range. NaN for an empty set.
    pub fn of(poses: &[[f64; 6]]) -> Self {
        let Some(first) = poses.first() else {
            return Self { n: 0, range: [f64::NAN; 6], std: [f64::NAN; 6] };
        };
        let mut range = [0.0; 6];
        let mut std = [0.0; 6];
        for k in 0..6 {
            let scale = if k < 3 { 1e3 } else { 180.0 / std::f64::consts::PI };
            let vals: Vec<f64> = poses.iter().map(|p| xyz_rpy_delta(p, first)[k] * scale).collect();
            let (lo, hi) =
                vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
            range[k] = hi - lo;
            let n = vals.len() as f64;
            let mean = vals.iter().sum::<f64>() / n;
            std[k] = (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
        }
        Self { n: poses.len(), range, std }
    }
}

/// Combined spread of repeated estimates of one pose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseSpread {
    /// Estimates in the set.
    pub n: usize,
    /// Translation σ, mm: √(mean over x, y, z of the per-axis variance) of the estimated origins.
    pub translation_mm: f64,
    /// Rotation σ, degrees: the same over the rotation vectors `log(R_mean⁻¹ R_i)` (R_mean the rotation mean).
    pub rotation_deg: f64,
    /// Per-axis translation σ (x, y, z), mm.
    pub translation_axes_mm: [f64; 3],
    /// Per-axis rotation σ about the mean rotation's axes, degrees.
    pub rotation_axes_deg: [f64; 3],
}

impl PoseSpread {
    /// The spread of `poses` (all of one object, world frame); NaN for an empty set, zero for one pose.
    pub fn of(poses: &[Isometry3<f64>]) -> Self {
        let Some(first) = poses.first() else {
            return Self {
                n: 0,
                translation_mm: f64::NAN,
                rotation_deg: f64::NAN,
                translation_axes_mm: [f64::NAN; 3],
                rotation_axes_deg: [f64::NAN; 3],
            };
        };
        let n = poses.len() as f64;
        let ts: Vec<Vector3<f64>> = poses.iter().map(|p| p.translation.vector * 1e3).collect();
        // The rotation mean: one Gauss-Newton step from the first pose is exact to well below 0.001° for
        // spreads of a few degrees; two make it insensitive to which pose comes first.
        let mut mean = first.rotation;
        for _ in 0..2 {
            let m =
                poses.iter().map(|p| (mean.inverse() * p.rotation).scaled_axis()).sum::<Vector3<f64>>() / n;
            mean *= UnitQuaternion::from_scaled_axis(m);
        }
        let rs: Vec<Vector3<f64>> =
            poses.iter().map(|p| (mean.inverse() * p.rotation).scaled_axis().map(f64::to_degrees)).collect();
        let axes = |vs: &[Vector3<f64>]| -> [f64; 3] {
            let m = vs.iter().sum::<Vector3<f64>>() / n;
            let var = vs.iter().map(|v| (v - m).component_mul(&(v - m))).sum::<Vector3<f64>>() / n;
            [var.x.sqrt(), var.y.sqrt(), var.z.sqrt()]
        };
        let (ta, ra) = (axes(&ts), axes(&rs));
        let combine = |a: [f64; 3]| ((a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) / 3.0).sqrt();
        Self {
            n: poses.len(),
            translation_mm: combine(ta),
            rotation_deg: combine(ra),
            translation_axes_mm: ta,
            rotation_axes_deg: ra,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;

    #[test]
    fn xyz_rpy_round_trips_euler_angles() {
        let t = Isometry3::from_parts(
            Translation3::new(0.7, -0.1, 0.72),
            UnitQuaternion::from_euler_angles(0.01, -0.02, 0.5),
        );
        let p = xyz_rpy(&t);
        for (a, b) in p.iter().zip([0.7, -0.1, 0.72, 0.01, -0.02, 0.5]) {
            assert!((a - b).abs() < 1e-12, "{p:?}");
        }
    }

    #[test]
    fn port_error_sees_rotation_through_the_lever_arm() {
        let t = from_xyz_rpy(&[0.7, 0.0, 0.72, 0.0, 0.0, 0.2]);
        assert!(port_error_mm(&t, &t) < 1e-9);
        // 1° of yaw about the engine origin moves the port (0.091 m from the z axis) by about 1.6 mm.
        let turned = from_xyz_rpy(&[0.7, 0.0, 0.72, 0.0, 0.0, 0.2 + 1f64.to_radians()]);
        let lever = (0.085f64.powi(2) + 0.035f64.powi(2)).sqrt();
        assert!((port_error_mm(&turned, &t) - lever * 1f64.to_radians() * 1e3).abs() < 0.01);
        let shifted = from_xyz_rpy(&[0.702, 0.0, 0.72, 0.0, 0.0, 0.2]);
        assert!((port_error_mm(&shifted, &t) - 2.0).abs() < 1e-9);
    }

    #[test]
    fn axis_spread_of_a_known_set() {
        let poses = [[0.0, 0.0, 0.0, 0.0, 0.0, 3.1], [0.002, 0.0, 0.0, 0.0, 0.0, -3.1]];
        let s = AxisSpread::of(&poses);
        assert!((s.range[0] - 2.0).abs() < 1e-9 && (s.std[0] - 1.0).abs() < 1e-9, "{s:?}");
        // Yaw 3.1 and −3.1 rad are 0.083 rad apart across ±π, not 6.2.
        let d = (std::f64::consts::TAU - 6.2).to_degrees();
        assert!((s.range[5] - d).abs() < 1e-9, "{s:?}");
    }

    #[test]
    fn pose_spread_sees_translation_and_rotation_scatter() {
        let base = Isometry3::from_parts(
            Translation3::new(0.7, 0.0, 0.72),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3),
        );
        assert_eq!(PoseSpread::of(&[base, base]).translation_mm, 0.0);
        // ±1 mm along x and ±1° about z: per-axis σ 1 mm and 1°, combined √(1/3).
        let poses: Vec<Isometry3<f64>> = [-1.0f64, 1.0]
            .iter()
            .map(|&s| {
                Isometry3::from_parts(
                    Translation3::new(0.7 + s * 1e-3, 0.0, 0.72),
                    base.rotation * UnitQuaternion::from_euler_angles(0.0, 0.0, s.to_radians()),
                )
            })
            .collect();
        let s = PoseSpread::of(&poses);
        assert!((s.translation_axes_mm[0] - 1.0).abs() < 1e-6, "{s:?}");
        assert!((s.rotation_deg - (1.0f64 / 3.0).sqrt()).abs() < 1e-6, "{s:?}");
        assert!((s.rotation_axes_deg[2] - 1.0).abs() < 1e-6, "{s:?}");
    }
}
