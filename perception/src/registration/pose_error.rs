//! Pose errors against the truth, symmetry-aware.

use super::Symmetry;
use nalgebra::{Isometry3, Matrix3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Success threshold on the translation error (the paper's experiment 1), millimetres.
pub const SUCCESS_TRANSLATION_MM: f64 = 50.0;
/// Success threshold on the rotation error, degrees.
pub const SUCCESS_ROTATION_DEG: f64 = 15.0;

/// Error of an estimated pose against the true one.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseError {
    /// Distance between the estimated and true object origins, millimetres (for a symmetric object, after the
    /// symmetry rotation that best matches the estimate).
    pub translation_mm: f64,
    /// Rotation error θ = acos(2⟨q_est, q_true⟩² − 1), degrees; for a symmetric object the minimum over its
    /// symmetry group.
    pub rotation_deg: f64,
    /// True when the object's symmetry was factored out.
    pub symmetry_aware: bool,
}

impl PoseError {
    /// The paper's success test: < 50 mm and < 15°.
    pub fn success(&self) -> bool {
        self.translation_mm < SUCCESS_TRANSLATION_MM && self.rotation_deg < SUCCESS_ROTATION_DEG
    }
}

/// θ = acos(2⟨q1,q2⟩² − 1) in radians.
pub fn rotation_distance_rad(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let d = a.coords.dot(&b.coords);
    (2.0 * d * d - 1.0).clamp(-1.0, 1.0).acos()
}

/// The symmetry rotation `S` (object frame) that brings `t_true * S` closest in rotation to `t_est`, or `None`
/// for an object without symmetry.
fn best_symmetry(
    t_est: &Isometry3<f64>,
    t_true: &Isometry3<f64>,
    symmetry: &Symmetry,
) -> Option<Isometry3<f64>> {
    let about = |axis: &Unit<Vector3<f64>>, point: &nalgebra::Point3<f64>, phi: f64| {
        let r = UnitQuaternion::from_axis_angle(axis, phi);
        // Rotation about the axis through `point`: p -> R (p - c) + c.
        Isometry3::from_parts((point.coords - r * point.coords).into(), r)
    };
    let (axis, point) = match symmetry {
        Symmetry::None => return None,
        Symmetry::Discrete { axis, point, order } => {
            let n = (*order).max(1);
            return (0..n).map(|k| about(axis, point, std::f64::consts::TAU * k as f64 / n as f64)).min_by(
                |a, b| {
                    let ea = rotation_distance_rad(&t_est.rotation, &(t_true * a).rotation);
                    let eb = rotation_distance_rad(&t_est.rotation, &(t_true * b).rotation);
                    ea.total_cmp(&eb)
                },
            );
        }
        Symmetry::Axial { axis, point } => (axis, point),
    };
    // Maximise tr(Sᵀ Q), Q = R_trueᵀ R_est, over rotations S about `axis`.
    let q: Matrix3<f64> = (t_true.rotation.inverse() * t_est.rotation).to_rotation_matrix().into_inner();
    let a: Vector3<f64> = axis.into_inner();
    let aqa = a.dot(&(q * a));
    let big_a = q.trace() - aqa;
    let k = a.cross_matrix();
    let big_b = k.component_mul(&q).sum();
    Some(about(axis, point, big_b.atan2(big_a)))
}

/// Error of `t_est` against `t_true` (both `T_frame_object`, any common frame), symmetry-aware for symmetric
/// objects (the cap and the funnel about their axis, the bottle's 2-fold body): a symmetry rotation is not an
/// error.
pub fn pose_error(t_est: &Isometry3<f64>, t_true: &Isometry3<f64>, symmetry: &Symmetry) -> PoseError {
    let (t_ref, aware) = match best_symmetry(t_est, t_true, symmetry) {
        Some(s) => (t_true * s, true),
        None => (*t_true, false),
    };
    PoseError {
        translation_mm: (t_est.translation.vector - t_ref.translation.vector).norm() * 1e3,
        rotation_deg: rotation_distance_rad(&t_est.rotation, &t_ref.rotation).to_degrees(),
        symmetry_aware: aware,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn rotation_about_the_symmetry_axis_is_not_an_error_but_tilt_is() {
        let t_true = Isometry3::new(Vector3::new(0.5, 0.1, 1.0), Vector3::new(0.3, -0.2, 0.1));
        let axial = Symmetry::Axial { axis: Vector3::z_axis(), point: Point3::new(0.0, 0.0, 0.05) };
        // Spin 70 deg about the object's z axis through (0, 0, 0.05): same physical pose.
        let spin = Isometry3::rotation_wrt_point(
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.2),
            Point3::new(0.0, 0.0, 0.05),
        );
        let e = pose_error(&(t_true * spin), &t_true, &axial);
        assert!(e.rotation_deg < 1e-6 && e.translation_mm < 1e-6, "{e:?}");
        assert!(e.symmetry_aware);
        let plain = pose_error(&(t_true * spin), &t_true, &Symmetry::None);
        assert!((plain.rotation_deg - 1.2f64.to_degrees()).abs() < 1e-6);
        // A 3 deg tilt about x still counts, combined with any spin.
        let tilt = Isometry3::rotation(Vector3::new(3f64.to_radians(), 0.0, 0.0));
        let e = pose_error(&(t_true * spin * tilt), &t_true, &axial);
        assert!((e.rotation_deg - 3.0).abs() < 1e-6, "{e:?}");
        // Two-fold: a half turn is free, a quarter turn is 90 deg.
        let two = Symmetry::discrete_about_z(2);
        let half = Isometry3::rotation(Vector3::new(0.0, 0.0, std::f64::consts::PI));
        assert!(pose_error(&(t_true * half), &t_true, &two).rotation_deg < 1e-6);
        let quarter = Isometry3::rotation(Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
        assert!((pose_error(&(t_true * quarter), &t_true, &two).rotation_deg - 90.0).abs() < 1e-6);
    }

    #[test]
    fn rotation_error_uses_the_quaternion_formula() {
        let a = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let b = UnitQuaternion::from_euler_angles(-0.2, 0.1, 0.5);
        let th = rotation_distance_rad(&a, &b);
        assert!((th - a.angle_to(&b)).abs() < 1e-9);
        // q and -q are the same rotation.
        let nb = UnitQuaternion::new_unchecked(-b.into_inner());
        assert!((rotation_distance_rad(&a, &nb) - th).abs() < 1e-12);
    }
}
