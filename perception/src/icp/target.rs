//! An ICP target: points, optional normals and a kd-tree built once and reused by every registration against it.

use super::IcpError;
use kiddo::{Eytzinger, FlatVec, KdTree, SquaredEuclidean};
use nalgebra::{Point3, Vector3};

/// The kd-tree layout: kiddo's Eytzinger stems over flat leaves of 16 points (measured here about 1.2-1.5x
/// faster per query than the default 32-point arena leaves for 2k-150k surface points).
type Tree = KdTree<f64, u32, Eytzinger, FlatVec<f64, u32, 3, 16>, 3, 16>;

/// Target cloud of ICP with its kd-tree (kiddo, immutable). Build it once per target and reuse it across
/// candidates and frames; it is `Sync`, so many registrations can share it from several threads.
pub struct IcpTarget {
    points: Vec<Point3<f64>>,
    normals: Option<Vec<Vector3<f64>>>,
    tree: Tree,
}

impl std::fmt::Debug for IcpTarget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IcpTarget")
            .field("points", &self.points.len())
            .field("normals", &self.normals.is_some())
            .finish()
    }
}

impl IcpTarget {
    /// A target from points (any frame, metres) and optional unit normals (required for point-to-plane).
    pub fn new(points: Vec<Point3<f64>>, normals: Option<Vec<Vector3<f64>>>) -> Result<Self, IcpError> {
        if points.is_empty() {
            return Err(IcpError::EmptyTarget);
        }
        if let Some(i) = points.iter().position(|p| !p.coords.iter().all(|c| c.is_finite())) {
            return Err(IcpError::NonFinite { which: "target", index: i });
        }
        if let Some(n) = &normals {
            if n.len() != points.len() {
                return Err(IcpError::NormalCount { points: points.len(), normals: n.len() });
            }
            if let Some(i) = n.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
                return Err(IcpError::NonFinite { which: "target normal", index: i });
            }
        }
        let arrays: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        let tree = Tree::new_from_slice(&arrays).map_err(|_| IcpError::InvalidParameter {
            name: "target",
            value: points.len() as f64,
            why: "kd-tree build failed",
        })?;
        Ok(Self { points, normals, tree })
    }

    /// Target points.
    pub fn points(&self) -> &[Point3<f64>] {
        &self.points
    }

    /// Target normals, when given.
    pub fn normals(&self) -> Option<&[Vector3<f64>]> {
        self.normals.as_deref()
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Always false (an empty target cannot be built).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Index of and squared distance (m²) to the nearest target point.
    #[inline]
    pub fn nearest(&self, p: &Point3<f64>) -> (usize, f64) {
        let r = self.tree.query(&[p.x, p.y, p.z]).nearest_one::<SquaredEuclidean<f64>>().execute();
        (r.item as usize, r.distance)
    }

    /// Approximate nearest target point (kd-tree descent to one leaf, no backtracking): index and squared
    /// distance (m²). Several times cheaper; the point returned may not be the nearest near leaf borders.
    #[inline]
    pub fn nearest_approx(&self, p: &Point3<f64>) -> (usize, f64) {
        let r = self.tree.query(&[p.x, p.y, p.z]).nearest_one::<SquaredEuclidean<f64>>().approx().execute();
        (r.item as usize, r.distance)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planar_and_duplicate_points_build_and_query_exactly() {
        // 10k points on the plane x = 0.1 (all equal on one axis), each one twice.
        let mut pts = Vec::new();
        for i in 0..100 {
            for j in 0..50 {
                let p = Point3::new(0.1, i as f64 * 0.002, j as f64 * 0.002);
                pts.push(p);
                pts.push(p);
            }
        }
        let t = IcpTarget::new(pts.clone(), None).unwrap();
        let (k, d2) = t.nearest(&Point3::new(0.103, 0.0501, 0.0301));
        assert!((d2 - (0.003f64.powi(2) + 0.0001f64.powi(2) * 2.0)).abs() < 1e-12, "{d2}");
        assert!((pts[k] - Point3::new(0.1, 0.05, 0.03)).norm() < 1e-12);
    }
}
