//! Normal estimation for unorganised clouds: the plane fitted (PCA) to each point's nearest neighbours within a
//! radius, oriented towards the cloud's viewpoint.

use super::{CloudError, PointCloud};
use crate::icp::kdtree::KdTree3;
use nalgebra::{Matrix3, Point3, SymmetricEigen, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Parameters of [`estimate_normals`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NormalParams {
    /// Neighbours are looked for within this radius, metres. Default 0.01 (Open3D's `KDTreeSearchParamHybrid`
    /// in the peers' bench).
    pub radius_m: f64,
    /// At most this many neighbours (the point itself included), the nearest. Default 30.
    pub max_neighbours: usize,
}

impl Default for NormalParams {
    fn default() -> Self {
        Self { radius_m: 0.01, max_neighbours: 30 }
    }
}

/// Unit normals of `cloud`, one per point, in the cloud's frame: the direction of least variance of the point's
/// neighbours (at most `max_neighbours` within `radius_m`, the point included), flipped to face the cloud's
/// viewpoint origin. A point with fewer than 3 neighbours, or whose neighbours are collinear, gets the unit
/// vector towards the viewpoint.
pub fn estimate_normals(cloud: &PointCloud, params: &NormalParams) -> Result<Vec<Vector3<f64>>, CloudError> {
    params.check()?;
    cloud.validate()?;
    if cloud.len() > u32::MAX as usize {
        return Err(CloudError::InvalidParameter {
            name: "points",
            value: cloud.len() as f64,
            why: "more than 2^32 - 1 points",
        });
    }
    let pts = cloud.as_arrays();
    let tree = KdTree3::new(&pts);
    let eye = cloud.viewpoint.origin;
    // Visit the points in tree order (neighbouring queries touch the same leaves), then put them back.
    let in_tree_order: Vec<Vector3<f64>> = tree
        .order()
        .par_iter()
        .with_min_len(2048)
        .map_init(
            || Vec::with_capacity(params.max_neighbours + 1),
            |buf, &i| normal_at(&tree, &cloud.points, i as usize, &eye, params, buf),
        )
        .collect();
    let mut normals = vec![Vector3::zeros(); pts.len()];
    for (&i, n) in tree.order().iter().zip(in_tree_order) {
        normals[i as usize] = n;
    }
    Ok(normals)
}

impl NormalParams {
    /// # Errors
    /// [`CloudError::InvalidParameter`] for a radius that is not positive and finite, or fewer than 3 neighbours.
    pub(crate) fn check(&self) -> Result<(), CloudError> {
        if !(self.radius_m > 0.0 && self.radius_m.is_finite()) {
            return Err(CloudError::InvalidParameter {
                name: "radius_m",
                value: self.radius_m,
                why: "must be positive and finite",
            });
        }
        if self.max_neighbours < 3 {
            return Err(CloudError::InvalidParameter {
                name: "max_neighbours",
                value: self.max_neighbours as f64,
                why: "a plane needs at least 3 points",
            });
        }
        Ok(())
    }
}

/// The normal of `points[i]` as [`estimate_normals`] gives it, with `tree` built over `points` (same order) and
/// `eye` the viewpoint it faces; `buf` is scratch space for the neighbours.
pub(crate) fn normal_at(
    tree: &KdTree3,
    points: &[Point3<f64>],
    i: usize,
    eye: &Point3<f64>,
    params: &NormalParams,
    buf: &mut Vec<(f64, u32)>,
) -> Vector3<f64> {
    let p = points[i];
    let to_eye = eye - p;
    let fallback = to_eye.try_normalize(1e-12).unwrap_or_else(Vector3::z);
    tree.k_nearest_within(&[p.x, p.y, p.z], params.max_neighbours, params.radius_m * params.radius_m, buf);
    if buf.len() < 3 {
        return fallback;
    }
    // Covariance about the neighbours' mean, relative to p for precision.
    let (mut s, mut ss) = (Vector3::zeros(), Matrix3::zeros());
    for &(_, j) in buf.iter() {
        let d = points[j as usize] - p;
        s += d;
        ss += d * d.transpose();
    }
    let n = buf.len() as f64;
    let mean = s / n;
    let cov = ss / n - mean * mean.transpose();
    let eig = SymmetricEigen::new(cov);
    let (mut lo, mut hi) = (0, 0);
    for k in 1..3 {
        if eig.eigenvalues[k] < eig.eigenvalues[lo] {
            lo = k;
        }
        if eig.eigenvalues[k] > eig.eigenvalues[hi] {
            hi = k;
        }
    }
    let mid = 3 - lo - hi;
    // Collinear (or coincident) neighbours do not define a plane.
    if lo == hi || eig.eigenvalues[mid] <= 1e-12 * eig.eigenvalues[hi].max(1e-300) {
        return fallback;
    }
    let v: Vector3<f64> = eig.eigenvectors.column(lo).into_owned();
    let v = v.try_normalize(1e-12).unwrap_or(fallback);
    if v.dot(&to_eye) < 0.0 {
        -v
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::Viewpoint;
    use nalgebra::{Point3, Unit};

    #[test]
    fn a_sphere_gets_radial_normals_facing_the_viewpoint() {
        // A 5 cm sphere (golden-spiral points, ~2 mm apart) seen from 1 m along +z: outward normals point to the
        // viewpoint on the near side, inward on the far side (the viewpoint rule), always radial.
        let n = 4000;
        let points: Vec<Point3<f64>> = (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let a = i as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
                Point3::new(0.05 * r * a.cos(), 0.05 * r * a.sin(), 0.05 * z)
            })
            .collect();
        let cloud = PointCloud {
            viewpoint: Viewpoint {
                origin: Point3::new(0.0, 0.0, 1.0),
                up: Unit::new_normalize(Vector3::y()),
                field_of_view: None,
            },
            ..PointCloud::from_points(points)
        };
        let normals = estimate_normals(&cloud, &NormalParams::default()).unwrap();
        for (p, nv) in cloud.points.iter().zip(&normals) {
            let radial = p.coords.normalize();
            assert!((nv.norm() - 1.0).abs() < 1e-9);
            assert!(nv.dot(&radial).abs() > 0.99, "{p:?}: {nv:?}");
            assert!(nv.dot(&(cloud.viewpoint.origin - p)) >= 0.0);
        }
    }

    #[test]
    fn bad_parameters_and_points_are_errors() {
        let cloud = PointCloud::from_points(vec![Point3::new(0.0, 0.0, 1.0); 5]);
        let bad = NormalParams { radius_m: 0.0, ..Default::default() };
        assert!(matches!(estimate_normals(&cloud, &bad), Err(CloudError::InvalidParameter { .. })));
        let bad = NormalParams { max_neighbours: 2, ..Default::default() };
        assert!(matches!(estimate_normals(&cloud, &bad), Err(CloudError::InvalidParameter { .. })));
        let mut nan = cloud.clone();
        nan.points[2].x = f64::NAN;
        assert!(estimate_normals(&nan, &NormalParams::default()).is_err());
        // Coincident points: no plane, the fallback faces the viewpoint (the origin).
        let n = estimate_normals(&cloud, &NormalParams::default()).unwrap();
        assert!(n.iter().all(|v| (v - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12));
    }
}
