//! Brute-force ray casting against a mesh (geometry checks and tests; the renderer has its own rasteriser).

use super::TriMesh;
use nalgebra::{Point3, Vector3};

/// The nearest intersection of a ray with a mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Distance along the ray, in units of the direction's length (metres for a unit direction).
    pub t: f64,
    /// Index of the triangle hit.
    pub triangle: usize,
    /// The hit point, mesh frame.
    pub point: Point3<f64>,
}

impl TriMesh {
    /// The nearest hit with `t > 1e-12` of the ray `origin + t * direction` (mesh frame), testing every
    /// triangle (Möller–Trumbore, both sides). O(triangles): for checks, not for rendering.
    pub fn ray_cast(&self, origin: &Point3<f64>, direction: &Vector3<f64>) -> Option<RayHit> {
        let mut best: Option<RayHit> = None;
        for i in 0..self.triangles.len() {
            let [a, b, c] = self.triangle(i);
            let e1 = b - a;
            let e2 = c - a;
            let p = direction.cross(&e2);
            let det = e1.dot(&p);
            if det.abs() < 1e-18 {
                continue;
            }
            let inv = 1.0 / det;
            let s = origin - a;
            let u = s.dot(&p) * inv;
            if !(0.0..=1.0).contains(&u) {
                continue;
            }
            let q = s.cross(&e1);
            let v = direction.dot(&q) * inv;
            if v < 0.0 || u + v > 1.0 {
                continue;
            }
            let t = e2.dot(&q) * inv;
            if t > 1e-12 && best.is_none_or(|h| t < h.t) {
                best = Some(RayHit { t, triangle: i, point: origin + direction * t });
            }
        }
        best
    }

    /// True when `point` lies inside the closed mesh: the majority vote of the crossing parity along three
    /// skewed ray directions (one ray grazing an edge or vertex can miscount; three rarely all do).
    /// Only meaningful for watertight meshes without overlapping shells.
    pub fn contains_point(&self, point: &Point3<f64>) -> bool {
        let dirs = [
            Vector3::new(0.5773, 0.5774, 0.5775),
            Vector3::new(-0.6137, 0.2919, 0.7336),
            Vector3::new(0.1871, -0.8412, -0.5073),
        ];
        let inside = dirs.iter().filter(|d| self.crossings(point, &d.normalize()) % 2 == 1).count();
        inside >= 2
    }

    /// Number of surface crossings of the ray from `point` along `dir` (walking hit to hit).
    fn crossings(&self, point: &Point3<f64>, dir: &Vector3<f64>) -> usize {
        let mut origin = *point;
        let mut crossings = 0;
        while let Some(hit) = self.ray_cast(&origin, dir) {
            crossings += 1;
            origin = hit.point + dir * 1e-9;
            if crossings > 10_000 {
                break;
            }
        }
        crossings
    }
}

#[cfg(test)]
mod tests {
    use crate::primitives::cuboid;
    use nalgebra::{Point3, Vector3};

    #[test]
    fn ray_hits_the_near_face_of_a_box() {
        let mesh = cuboid(Vector3::new(2.0, 2.0, 2.0));
        let hit = mesh.ray_cast(&Point3::new(-5.0, 0.1, 0.2), &Vector3::x()).unwrap();
        assert!((hit.t - 4.0).abs() < 1e-12);
        assert!(mesh.ray_cast(&Point3::new(-5.0, 3.0, 0.0), &Vector3::x()).is_none());
        assert!(mesh.contains_point(&Point3::new(0.3, -0.2, 0.1)));
        assert!(!mesh.contains_point(&Point3::new(1.3, -0.2, 0.1)));
    }
}
