//! An ICP target: points, optional normals and a kd-tree built once and reused by every registration against it.

use super::kdtree::KdTree3;
use super::projective::{ProjectiveIndex, ProjectiveView};
use super::IcpError;
use crate::cloud::normals::normal_at;
use crate::cloud::{CloudError, NormalParams};
use nalgebra::{Point3, Vector3};
use std::sync::OnceLock;

/// Normals estimated on first use (see [`IcpTarget::with_estimated_normals`]), per original point index.
struct LazyNormals {
    params: NormalParams,
    eye: Point3<f64>,
    cells: Vec<OnceLock<Vector3<f64>>>,
}

/// Target cloud of ICP with its kd-tree (static, gated exact search: [`IcpTarget::nearest_within`]). Build it once per target and reuse it across
/// candidates and frames; it is `Sync`, so many registrations can share it from several threads.
pub struct IcpTarget {
    points: Vec<Point3<f64>>,
    normals: Option<Vec<Vector3<f64>>>,
    /// The normals in the tree's order (position `i` holds the normal of the tree's `i`-th point), so that a pass
    /// reads the normal of a correspondence next to the coordinates its search just scanned.
    tree_normals: Option<Vec<Vector3<f64>>>,
    tree: KdTree3,
    /// Projective association into a camera that saw the target (see [`IcpTarget::with_view`]); keys are tree
    /// positions.
    view: Option<ProjectiveIndex>,
    /// Normals estimated when a pass first needs them (`normals` and `tree_normals` are then `None`).
    lazy: Option<LazyNormals>,
}

/// A projective correspondence: the target point, its normal (when the target has normals), the squared
/// distance (m²) and the point's tree position.
pub(crate) type ProjectivePair = (Point3<f64>, Option<Vector3<f64>>, f64, u32);

impl std::fmt::Debug for IcpTarget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IcpTarget")
            .field("points", &self.points.len())
            .field("normals", &self.normals.is_some())
            .field("view", &self.view.is_some())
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
        if points.len() > u32::MAX as usize {
            return Err(IcpError::InvalidParameter {
                name: "target",
                value: points.len() as f64,
                why: "more than 2^32 - 1 points",
            });
        }
        let tree = KdTree3::new(&arrays);
        let tree_normals = normals.as_ref().map(|n| tree.order().iter().map(|&i| n[i as usize]).collect());
        Ok(Self { points, normals, tree_normals, tree, view: None, lazy: None })
    }

    /// A target without given normals whose normals are estimated when an ICP pass first pairs a point with it:
    /// each the normal [`crate::cloud::estimate_normals`] gives that point in a cloud of these points whose
    /// viewpoint is at `eye` (the same neighbours, the same plane fit, the same orientation), computed once.
    /// Point-to-plane against a large scene then pays for the normals of the few points it ever pairs with, not
    /// for every point's.
    ///
    /// # Errors
    /// As [`IcpTarget::new`]; [`IcpError::InvalidParameter`] for invalid normal parameters.
    pub fn with_estimated_normals(
        points: Vec<Point3<f64>>,
        params: &NormalParams,
        eye: Point3<f64>,
    ) -> Result<Self, IcpError> {
        // The same parameter errors as estimate_normals, naming the field.
        params.check().map_err(|e| match e {
            CloudError::InvalidParameter { name, value, why } => {
                IcpError::InvalidParameter { name, value, why }
            }
            other => unreachable!("NormalParams::check only reports parameters: {other}"),
        })?;
        if !eye.coords.iter().all(|c| c.is_finite()) {
            return Err(IcpError::NonFinite { which: "normal viewpoint", index: 0 });
        }
        let mut t = Self::new(points, None)?;
        t.lazy = Some(LazyNormals {
            params: *params,
            eye,
            cells: (0..t.points.len()).map(|_| OnceLock::new()).collect(),
        });
        Ok(t)
    }

    /// Whether the target has normals, given or estimated on use.
    pub fn has_normals(&self) -> bool {
        self.normals.is_some() || self.lazy.is_some()
    }

    /// The normal of point `j` (an index into [`IcpTarget::points`]): given, or estimated now (once).
    #[inline]
    pub(crate) fn normal(&self, j: usize) -> Option<Vector3<f64>> {
        if let Some(n) = &self.normals {
            return Some(n[j]);
        }
        let lazy = self.lazy.as_ref()?;
        Some(*lazy.cells[j].get_or_init(|| {
            let mut buf = Vec::with_capacity(lazy.params.max_neighbours + 1);
            normal_at(&self.tree, &self.points, j, &lazy.eye, &lazy.params, &mut buf)
        }))
    }

    /// The normal of tree position `at`.
    #[inline]
    fn tree_normal(&self, at: usize) -> Option<Vector3<f64>> {
        match &self.tree_normals {
            Some(n) => Some(n[at]),
            // No given normals: estimated ones, or none.
            None => self.normal(self.original_index(at as u32)),
        }
    }

    /// The same target with a camera that sees it (e.g. the render camera of a ray-cast candidate), for the
    /// projective association of coarse ICP passes ([`super::IcpParams::projective_coarse`]): each point is
    /// indexed at the pixel it projects to, the front-most one per pixel.
    ///
    /// # Errors
    /// [`IcpError::InvalidParameter`] for an empty (0 pixels), too large (over 8192 pixels a side) or
    /// non-finite view.
    pub fn with_view(mut self, view: &ProjectiveView) -> Result<Self, IcpError> {
        let tree = &self.tree;
        self.view =
            Some(ProjectiveIndex::new(view, (0..self.points.len()).map(|at| (at as u32, tree.point(at))))?);
        Ok(self)
    }

    /// The index in [`IcpTarget::points`] of tree position `at`.
    #[inline]
    pub(crate) fn original_index(&self, at: u32) -> usize {
        self.tree.order()[at as usize] as usize
    }

    /// Whether the target has a view for projective association ([`IcpTarget::with_view`]).
    pub fn has_view(&self) -> bool {
        self.view.is_some()
    }

    /// Projective correspondence of `p` (target frame): among the target points indexed in the 3x3 pixels about
    /// `p`'s projection into the target's view, the nearest within `sqrt(max_d2)`, as its coordinates, normal,
    /// squared distance and tree position (a search hint for [`IcpTarget::nearest_within_hinted`]). `None`
    /// without a view, behind or outside it, or beyond the gate. Not the nearest target point in general.
    #[inline]
    pub(crate) fn nearest_projective(
        &self,
        p: &Point3<f64>,
        max_d2: f64,
        with_normal: bool,
    ) -> Option<ProjectivePair> {
        let view = self.view.as_ref()?;
        let (at, [x, y, z], d2) = view.nearest_within(p, max_d2, |at| self.tree.point(at as usize))?;
        Some((Point3::new(x, y, z), with_normal.then(|| self.tree_normal(at as usize)).flatten(), d2, at))
    }

    /// Target points.
    pub fn points(&self) -> &[Point3<f64>] {
        &self.points
    }

    /// Target normals, when given (`None` for normals estimated on use: see [`IcpTarget::has_normals`]).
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
        // A non-empty tree always has a nearest point at an infinite gate.
        self.tree.nearest_within(&[p.x, p.y, p.z], f64::INFINITY).unwrap_or((0, f64::INFINITY))
    }

    /// The nearest target point when it is at most `sqrt(max_d2)` metres away: index and squared distance
    /// (m²). Exact; the gate bounds the search, so points far from the target are cheap.
    #[inline]
    pub fn nearest_within(&self, p: &Point3<f64>, max_d2: f64) -> Option<(usize, f64)> {
        self.tree.nearest_within(&[p.x, p.y, p.z], max_d2)
    }

    /// [`IcpTarget::nearest_within`] with a search hint: `hint` is this call's state for one query stream (e.g.
    /// one source point across ICP iterations; start with `u32::MAX`), updated to where this answer was found.
    /// A close hint makes the search start at that answer's kd-tree leaf and often end there, cheaper than a
    /// search from the root; the distance found is the same.
    #[inline]
    pub fn nearest_within_hinted(
        &self,
        p: &Point3<f64>,
        max_d2: f64,
        hint: &mut u32,
    ) -> Option<(usize, f64)> {
        self.tree.nearest_hinted(&[p.x, p.y, p.z], max_d2, hint)
    }

    /// [`IcpTarget::nearest_within_hinted`] answering with the point itself: its coordinates, its normal (when the
    /// target has normals) and the squared distance (m²). The same point as the index the other call returns.
    #[inline]
    pub(crate) fn nearest_point_hinted(
        &self,
        p: &Point3<f64>,
        max_d2: f64,
        hint: &mut u32,
        with_normal: bool,
    ) -> Option<(Point3<f64>, Option<Vector3<f64>>, f64)> {
        let (_, d2) = self.tree.nearest_hinted(&[p.x, p.y, p.z], max_d2, hint)?;
        // The search leaves the answer's tree position in the hint.
        let at = *hint as usize;
        let [x, y, z] = self.tree.point(at);
        Some((Point3::new(x, y, z), with_normal.then(|| self.tree_normal(at)).flatten(), d2))
    }

    /// Approximate nearest target point (kd-tree descent to one leaf, no backtracking): index and squared
    /// distance (m²). Several times cheaper; the point returned may not be the nearest near leaf borders.
    #[inline]
    pub fn nearest_approx(&self, p: &Point3<f64>) -> (usize, f64) {
        self.tree.nearest_approx_within(&[p.x, p.y, p.z], f64::INFINITY).unwrap_or((0, f64::INFINITY))
    }

    /// [`IcpTarget::nearest_approx`] within a gate of `sqrt(max_d2)` metres.
    #[inline]
    pub fn nearest_approx_within(&self, p: &Point3<f64>, max_d2: f64) -> Option<(usize, f64)> {
        self.tree.nearest_approx_within(&[p.x, p.y, p.z], max_d2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::{estimate_normals, PointCloud, Viewpoint};
    use crate::icp::{icp, IcpMethod, IcpParams};
    use nalgebra::Isometry3;

    #[test]
    fn normals_estimated_on_use_are_estimate_normals_and_give_the_same_icp() {
        // A wavy sheet seen from above, and a moved copy of part of it as the source.
        let pts: Vec<Point3<f64>> = (0..120)
            .flat_map(|i| (0..100).map(move |j| (i as f64 * 0.002, j as f64 * 0.002)))
            .map(|(x, y)| Point3::new(x, y, 0.01 * (x * 40.0).sin() * (y * 30.0).cos()))
            .collect();
        let eye = Point3::new(0.1, 0.1, 1.0);
        let cloud = PointCloud {
            viewpoint: Viewpoint { origin: eye, ..Default::default() },
            ..PointCloud::from_points(pts.clone())
        };
        let params = NormalParams::default();
        let eager = estimate_normals(&cloud, &params).unwrap();
        let lazy = IcpTarget::with_estimated_normals(pts.clone(), &params, eye).unwrap();
        assert!(lazy.has_normals() && lazy.normals().is_none());
        for j in (0..pts.len()).step_by(97) {
            assert_eq!(lazy.normal(j), Some(eager[j]), "point {j}");
        }
        let src: Vec<Point3<f64>> = pts
            .iter()
            .step_by(7)
            .map(|p| Isometry3::new(Vector3::new(0.003, -0.002, 0.001), Vector3::new(0.01, 0.02, -0.015)) * p)
            .collect();
        let p = IcpParams { method: IcpMethod::PointToPlane, ..IcpParams::default() };
        let a = icp(&src, &IcpTarget::new(pts.clone(), Some(eager)).unwrap(), &Isometry3::identity(), &p)
            .unwrap();
        let b = icp(
            &src,
            &IcpTarget::with_estimated_normals(pts, &params, eye).unwrap(),
            &Isometry3::identity(),
            &p,
        )
        .unwrap();
        assert_eq!(a, b);
        assert!(a.converged && a.inlier_rmse_m < 1e-4, "{a:?}");
        let bad = NormalParams { max_neighbours: 2, ..params };
        assert!(matches!(
            IcpTarget::with_estimated_normals(vec![eye], &bad, eye),
            Err(IcpError::InvalidParameter { .. })
        ));
    }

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
