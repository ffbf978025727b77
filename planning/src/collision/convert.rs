//! The nalgebra ↔ parry (glam) boundary and shape construction from robot geometry and object meshes.

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::shape::SharedShape;
use robots::Shape;
use scenes::mesh::TriMesh;

use crate::error::PlanningError;

/// nalgebra pose → parry pose.
#[inline]
pub fn to_pose(t: &Isometry3<f64>) -> Pose {
    let v = t.translation.vector;
    let q = t.rotation.quaternion().coords; // (x, y, z, w)
    Pose::from_parts(Vector::new(v.x, v.y, v.z), Rotation::from_xyzw(q.x, q.y, q.z, q.w))
}

/// parry vector → nalgebra point.
#[inline]
pub fn to_point(v: Vector) -> Point3<f64> {
    Point3::new(v.x, v.y, v.z)
}

/// parry vector → nalgebra vector.
#[inline]
pub fn to_vector(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// A parry shape for a URDF primitive, and the pose of the parry shape in the URDF geometry frame (parry's
/// cylinder runs along y, URDF's along z).
///
/// # Errors
/// [`PlanningError::Shape`] for meshes (collision meshes are not supported; the URDFs use primitives) and
/// degenerate sizes.
pub fn urdf_shape(name: &str, shape: &Shape) -> Result<(SharedShape, Isometry3<f64>), PlanningError> {
    let bad = |reason: &str| PlanningError::Shape { name: name.into(), reason: reason.into() };
    let positive = |x: f64| x.is_finite() && x > 0.0;
    match shape {
        Shape::Box { size } => {
            if !size.iter().all(|&s| positive(s)) {
                return Err(bad("box size must be positive"));
            }
            Ok((SharedShape::cuboid(size.x / 2.0, size.y / 2.0, size.z / 2.0), Isometry3::identity()))
        }
        Shape::Sphere { radius } if positive(*radius) => {
            Ok((SharedShape::ball(*radius), Isometry3::identity()))
        }
        Shape::Cylinder { radius, length } if positive(*radius) && positive(*length) => Ok((
            SharedShape::cylinder(length / 2.0, *radius),
            Isometry3::from_parts(Default::default(), UnitQuaternion::from_euler_angles(FRAC_PI_2, 0.0, 0.0)),
        )),
        Shape::Capsule { radius, length } if positive(*radius) && *length >= 0.0 => {
            if *length == 0.0 {
                Ok((SharedShape::ball(*radius), Isometry3::identity()))
            } else {
                Ok((SharedShape::capsule_z(length / 2.0, *radius), Isometry3::identity()))
            }
        }
        Shape::Mesh { filename, .. } => Err(bad(&format!("collision mesh '{filename}' is not supported"))),
        _ => Err(bad("non-positive dimension")),
    }
}

/// Convex hull of a mesh (in the mesh's frame).
///
/// # Errors
/// [`PlanningError::Shape`] if the hull is degenerate (flat or fewer than 4 points).
pub fn hull_shape(name: &str, mesh: &TriMesh) -> Result<SharedShape, PlanningError> {
    let pts: Vec<Vector> = mesh.vertices.iter().map(|p| Vector::new(p.x, p.y, p.z)).collect();
    SharedShape::convex_hull(&pts)
        .ok_or_else(|| PlanningError::Shape { name: name.into(), reason: "degenerate convex hull".into() })
}

/// The mesh itself as a (possibly non-convex) triangle-mesh shape.
///
/// # Errors
/// [`PlanningError::Shape`] if parry rejects the mesh (no triangles, bad indices).
pub fn trimesh_shape(name: &str, mesh: &TriMesh) -> Result<SharedShape, PlanningError> {
    let pts: Vec<Vector> = mesh.vertices.iter().map(|p| Vector::new(p.x, p.y, p.z)).collect();
    SharedShape::trimesh(pts, mesh.triangles.clone())
        .map_err(|e| PlanningError::Shape { name: name.into(), reason: format!("{e:?}") })
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::query;

    #[test]
    fn pose_conversion_round_trips_points() {
        let t = Isometry3::from_parts(
            nalgebra::Translation3::new(0.1, -0.2, 0.3),
            UnitQuaternion::from_euler_angles(0.3, -0.5, 1.2),
        );
        let p = Point3::new(0.4, 0.5, -0.6);
        let q = to_pose(&t) * Vector::new(p.x, p.y, p.z);
        assert!((to_point(q) - t * p).norm() < 1e-12);
    }

    #[test]
    fn urdf_cylinder_runs_along_z() {
        let (s, fix) = urdf_shape("c", &Shape::Cylinder { radius: 0.05, length: 0.4 }).unwrap();
        let ball = SharedShape::ball(0.01);
        // A ball 0.25 m up the z axis is 0.05 - 0.01 = 0.04 m above the cylinder's top face (at z = 0.2).
        let d =
            query::distance(&to_pose(&fix), &*s, &to_pose(&Isometry3::translation(0.0, 0.0, 0.25)), &*ball)
                .unwrap()
                .distance;
        assert!((d - 0.04).abs() < 1e-9, "{d}");
        assert!(
            urdf_shape("m", &Shape::Mesh { filename: "x.stl".into(), scale: Vector3::repeat(1.0) }).is_err()
        );
        assert!(urdf_shape("b", &Shape::Box { size: Vector3::new(0.1, 0.0, 0.1) }).is_err());
    }
}
