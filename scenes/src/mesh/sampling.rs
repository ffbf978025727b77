//! Area-weighted random surface samples.

use super::TriMesh;
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

impl TriMesh {
    /// `n` points drawn uniformly over the surface area (a triangle is picked with probability proportional
    /// to its area, then a uniform point inside it), each with its triangle's unit outward normal. Mesh frame,
    /// metres. Same `seed`, same samples. Empty when the mesh has no area.
    ///
    /// Every triangle counts, including faces hidden inside overlapping shells (see the object docs);
    /// [`TriMesh::sample_exterior_surface`] skips those.
    pub fn sample_surface(&self, n: usize, seed: u64) -> Vec<(Point3<f64>, Vector3<f64>)> {
        self.sample_surface_indexed(n, seed).into_iter().map(|(p, n, _)| (p, n)).collect()
    }

    /// [`TriMesh::sample_surface`] with the index of each sample's triangle.
    pub(crate) fn sample_surface_indexed(
        &self,
        n: usize,
        seed: u64,
    ) -> Vec<(Point3<f64>, Vector3<f64>, usize)> {
        let mut cumulative = Vec::with_capacity(self.triangles.len());
        let mut total = 0.0;
        for i in 0..self.triangles.len() {
            let [a, b, c] = self.triangle(i);
            total += 0.5 * (b - a).cross(&(c - a)).norm();
            cumulative.push(total);
        }
        if n == 0 || total <= 0.0 {
            return Vec::new();
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let target = rng.random::<f64>() * total;
                // First triangle whose cumulative area exceeds the target (zero-area ones are never picked).
                let i = cumulative.partition_point(|&c| c <= target).min(cumulative.len() - 1);
                let [a, b, c] = self.triangle(i);
                // Uniform barycentric sample: fold the unit square onto the triangle.
                let (mut u, mut v) = (rng.random::<f64>(), rng.random::<f64>());
                if u + v > 1.0 {
                    u = 1.0 - u;
                    v = 1.0 - v;
                }
                (a + (b - a) * u + (c - a) * v, self.face_normal(i), i)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use crate::primitives::cuboid;
    use nalgebra::Vector3;

    #[test]
    fn samples_lie_on_the_surface_spread_by_area_and_are_reproducible() {
        // Box 1 x 1 x 0.1: the two big faces hold 2 / 2.4 of the area.
        let mesh = cuboid(Vector3::new(1.0, 1.0, 0.1));
        let samples = mesh.sample_surface(20_000, 3);
        assert_eq!(samples, mesh.sample_surface(20_000, 3));
        assert_ne!(samples, mesh.sample_surface(20_000, 4));
        let mut big = 0;
        for (p, n) in &samples {
            let on_face = (p.x.abs() - 0.5).abs() < 1e-9
                || (p.y.abs() - 0.5).abs() < 1e-9
                || (p.z.abs() - 0.05).abs() < 1e-9;
            assert!(on_face, "{p:?} off the surface");
            assert!((n.norm() - 1.0).abs() < 1e-12);
            if n.z.abs() > 0.99 {
                assert!((p.z.abs() - 0.05).abs() < 1e-9);
                big += 1;
            }
        }
        let frac = big as f64 / samples.len() as f64;
        assert!((frac - 2.0 / 2.4).abs() < 0.01, "big-face fraction {frac}");
    }
}
