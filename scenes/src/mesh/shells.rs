//! Connected shells, and surface samples that skip faces hidden inside other shells.
//!
//! Assembled objects (the engine) are unions of overlapping closed shells; their faces inside another shell
//! are not part of the visible solid. Removing them exactly needs mesh booleans; sampling only the exterior
//! needs just a point-in-shell test per sample, which is what model-point generation (ICP) wants.

use super::TriMesh;
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

impl TriMesh {
    /// The connected components of the mesh (triangles linked through shared vertices), as triangle index
    /// lists, ordered by their first triangle.
    pub fn shells(&self) -> Vec<Vec<usize>> {
        let mut parent: Vec<usize> = (0..self.vertices.len()).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        for t in &self.triangles {
            let a = root(&mut parent, t[0] as usize);
            for &v in &t[1..] {
                let b = root(&mut parent, v as usize);
                parent[b] = a;
            }
        }
        let mut index_of_root = std::collections::HashMap::new();
        let mut shells: Vec<Vec<usize>> = Vec::new();
        for (i, t) in self.triangles.iter().enumerate() {
            let r = root(&mut parent, t[0] as usize);
            let k = *index_of_root.entry(r).or_insert_with(|| {
                shells.push(Vec::new());
                shells.len() - 1
            });
            shells[k].push(i);
        }
        shells
    }

    /// The triangles `tris` as a mesh of their own (vertices renumbered).
    pub fn submesh(&self, tris: &[usize]) -> TriMesh {
        TriMesh::new(self.vertices.clone(), tris.iter().map(|&i| self.triangles[i]).collect())
            .without_unused_vertices()
    }

    /// Like [`TriMesh::sample_surface`], but every sample that lies inside another shell of the mesh (a face
    /// hidden where parts overlap) is rejected and redrawn, so all `n` samples are on the exterior of the
    /// union of shells. Where faces of two shells coincide, both contribute samples. Assumes each shell is
    /// closed (watertight). Returns fewer than `n` samples only if almost all area is hidden.
    pub fn sample_exterior_surface(&self, n: usize, seed: u64) -> Vec<(Point3<f64>, Vector3<f64>)> {
        let shells = self.shells();
        let mut shell_of = vec![0; self.triangles.len()];
        for (k, s) in shells.iter().enumerate() {
            for &t in s {
                shell_of[t] = k;
            }
        }
        let meshes: Vec<TriMesh> = shells.iter().map(|s| self.submesh(s)).collect();
        let boxes: Vec<_> = meshes.iter().map(|m| m.aabb()).collect();
        // Map a sample back to its triangle's shell: draw with the same sampler, but with triangle indices.
        let mut out = Vec::with_capacity(n);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut attempts = 0;
        while out.len() < n && attempts < 50 * n.max(1) {
            let batch = self.sample_surface_indexed(n - out.len(), rng.random());
            if batch.is_empty() {
                break;
            }
            for (p, normal, tri) in batch {
                attempts += 1;
                let probe = p + normal * 1e-6;
                let own = shell_of[tri];
                let hidden = meshes.iter().enumerate().any(|(k, m)| {
                    k != own
                        && boxes[k]
                            .is_some_and(|(lo, hi)| (0..3).all(|a| probe[a] >= lo[a] && probe[a] <= hi[a]))
                        && m.contains_point(&probe)
                });
                if !hidden {
                    out.push((p, normal));
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use crate::primitives::cuboid;
    use nalgebra::{Isometry3, Vector3};

    #[test]
    fn overlapping_boxes_are_two_shells_and_exterior_samples_avoid_the_overlap() {
        // A = [0,1]³, B = [0.5,1.5]×[0,1]×[0,1]: the union is the box [0,1.5]×[0,1]×[0,1].
        let mut mesh = cuboid(Vector3::repeat(1.0)).transformed(&Isometry3::translation(0.5, 0.5, 0.5));
        mesh.append(&cuboid(Vector3::repeat(1.0)).transformed(&Isometry3::translation(1.0, 0.5, 0.5)));
        assert_eq!(mesh.shells().len(), 2);
        let samples = mesh.sample_exterior_surface(4000, 2);
        assert_eq!(samples.len(), 4000);
        let on = |v: f64, a: f64| (v - a).abs() < 1e-9;
        for (p, _) in &samples {
            let boundary =
                on(p.x, 0.0) || on(p.x, 1.5) || on(p.y, 0.0) || on(p.y, 1.0) || on(p.z, 0.0) || on(p.z, 1.0);
            assert!(boundary, "{p:?} is inside the union");
        }
        // The plain sampler does put points on the hidden faces x = 0.5 and x = 1.
        let hidden = mesh
            .sample_surface(4000, 2)
            .iter()
            .filter(|(p, _)| {
                (on(p.x, 1.0) || on(p.x, 0.5))
                    && p.y > 1e-9
                    && p.y < 1.0 - 1e-9
                    && p.z > 1e-9
                    && p.z < 1.0 - 1e-9
            })
            .count();
        assert!(hidden > 500, "{hidden}");
    }
}
