//! Seeded uniform sampling of a mesh surface (the "plain full-model cloud" SegICP's candidates improve on, and
//! benchmark models).

use super::PreparedMesh;
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` points drawn uniformly over the mesh surface (area-weighted), with their face normals, object frame.
/// Same seed, same points.
pub fn sample_surface(mesh: &PreparedMesh, n: usize, seed: u64) -> (Vec<Point3<f64>>, Vec<Vector3<f64>>) {
    let mut cdf = Vec::with_capacity(mesh.num_triangles());
    let mut acc = 0.0;
    for t in 0..mesh.num_triangles() {
        let [a, b, c] = mesh.triangle(t);
        acc += 0.5 * (b - a).cross(&(c - a)).norm();
        cdf.push(acc);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pts = Vec::with_capacity(n);
    let mut nrm = Vec::with_capacity(n);
    for _ in 0..n {
        let x = rng.random::<f64>() * acc;
        let t = cdf.partition_point(|&c| c < x).min(cdf.len() - 1);
        let [a, b, c] = mesh.triangle(t);
        let (mut u, mut v) = (rng.random::<f64>(), rng.random::<f64>());
        if u + v > 1.0 {
            u = 1.0 - u;
            v = 1.0 - v;
        }
        pts.push(a + (b - a) * u + (c - a) * v);
        nrm.push(mesh.face_normal(t));
    }
    (pts, nrm)
}
