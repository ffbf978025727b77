//! Per-vertex normals.

use super::TriMesh;
use nalgebra::Vector3;

impl TriMesh {
    /// Unit vertex normals, each the area-weighted mean of the normals of the triangles that use the vertex
    /// (the un-normalised cross product of a triangle is twice its area times its normal, so summing cross
    /// products weights by area). A vertex used by no non-degenerate triangle gets a zero vector.
    ///
    /// Meshes here share vertices across sharp edges (a box has 8 vertices), so these normals are smoothed
    /// across creases: use [`TriMesh::face_normal`] for flat shading.
    pub fn vertex_normals(&self) -> Vec<Vector3<f64>> {
        let mut normals = vec![Vector3::zeros(); self.vertices.len()];
        for t in &self.triangles {
            let [a, b, c] = [t[0] as usize, t[1] as usize, t[2] as usize];
            let n = (self.vertices[b] - self.vertices[a]).cross(&(self.vertices[c] - self.vertices[a]));
            for &v in &[a, b, c] {
                normals[v] += n;
            }
        }
        for n in &mut normals {
            let len = n.norm();
            if len > 0.0 {
                *n /= len;
            }
        }
        normals
    }
}

#[cfg(test)]
mod tests {
    use crate::primitives::cuboid;
    use nalgebra::Vector3;

    #[test]
    fn box_corner_normals_point_diagonally_outward() {
        let mesh = cuboid(Vector3::new(1.0, 1.0, 1.0));
        for (p, n) in mesh.vertices.iter().zip(mesh.vertex_normals()) {
            assert!((n.norm() - 1.0).abs() < 1e-12);
            // Every corner normal points away from the centre.
            assert!(p.coords.dot(&n) > 0.0, "corner {p:?} normal {n:?}");
        }
    }
}
