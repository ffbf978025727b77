//! The one boundary between nalgebra (used everywhere in this workspace) and the glam types of rapier/parry.
//!
//! Everything outside this module speaks nalgebra f64; rapier's `Vector` (`DVec3`), `Pose` (`DPose3`) and
//! `Rotation` (`DQuat`) only appear here and inside the rapier calls of the physics world.

use nalgebra::{Isometry3, Matrix3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Matrix, Pose, Rotation, Vector};

/// nalgebra vector → rapier vector.
#[inline]
pub fn vec_to_rapier(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// nalgebra point → rapier vector (rapier uses vectors for points).
#[inline]
pub fn point_to_rapier(p: &Point3<f64>) -> Vector {
    Vector::new(p.x, p.y, p.z)
}

/// rapier vector → nalgebra vector.
#[inline]
pub fn vec_from_rapier(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// rapier vector → nalgebra point.
#[inline]
pub fn point_from_rapier(v: Vector) -> Point3<f64> {
    Point3::new(v.x, v.y, v.z)
}

/// nalgebra unit quaternion → rapier rotation.
#[inline]
pub fn rot_to_rapier(q: &UnitQuaternion<f64>) -> Rotation {
    Rotation::from_xyzw(q.i, q.j, q.k, q.w)
}

/// rapier rotation → nalgebra unit quaternion (renormalised).
#[inline]
pub fn rot_from_rapier(r: Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(Quaternion::new(r.w, r.x, r.y, r.z))
}

/// nalgebra isometry (`T_a_b`) → rapier pose (same meaning: pose of b in a).
#[inline]
pub fn iso_to_rapier(t: &Isometry3<f64>) -> Pose {
    Pose::from_parts(vec_to_rapier(&t.translation.vector), rot_to_rapier(&t.rotation))
}

/// rapier pose → nalgebra isometry.
#[inline]
pub fn iso_from_rapier(p: &Pose) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(vec_from_rapier(p.translation)), rot_from_rapier(p.rotation))
}

/// nalgebra 3x3 matrix → rapier matrix (column-major both).
#[inline]
pub fn mat3_to_rapier(m: &Matrix3<f64>) -> Matrix {
    Matrix::from_cols(
        vec_to_rapier(&m.column(0).into_owned()),
        vec_to_rapier(&m.column(1).into_owned()),
        vec_to_rapier(&m.column(2).into_owned()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_round_trip_and_action_agree() {
        let t = Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.4, -0.5, 0.6));
        let p = iso_to_rapier(&t);
        let back = iso_from_rapier(&p);
        assert!((back.translation.vector - t.translation.vector).norm() < 1e-15);
        assert!(back.rotation.angle_to(&t.rotation) < 1e-12);
        let x = Point3::new(0.3, 0.7, -0.1);
        let a = t * x;
        let b = point_from_rapier(p.transform_point(point_to_rapier(&x)));
        assert!((a - b).norm() < 1e-14);
    }

    #[test]
    fn matrix_columns_kept() {
        let m = Matrix3::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0);
        let r = mat3_to_rapier(&m);
        let v = Vector3::new(0.1, 0.2, 0.3);
        let a = m * v;
        let b = vec_from_rapier(r * vec_to_rapier(&v));
        assert!((a - b).norm() < 1e-14);
    }
}
