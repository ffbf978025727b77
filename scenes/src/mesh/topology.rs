//! Topology checks and repair: watertightness and vertex welding.

use super::TriMesh;
use nalgebra::Point3;
use std::collections::HashMap;

impl TriMesh {
    /// True when the mesh is a closed, consistently oriented 2-manifold surface (possibly several shells):
    /// every directed edge `a→b` occurs in exactly one triangle and its reverse `b→a` in exactly one other.
    /// An empty mesh, a degenerate triangle (repeated index) or an out-of-range index makes it false.
    pub fn is_watertight(&self) -> bool {
        if self.triangles.is_empty() {
            return false;
        }
        let n = self.vertices.len() as u32;
        let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(self.triangles.len() * 3);
        for t in &self.triangles {
            if t.iter().any(|&i| i >= n) || t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return false;
            }
            for k in 0..3 {
                *directed.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        directed.iter().all(|(&(a, b), &count)| count == 1 && directed.get(&(b, a)) == Some(&1))
    }

    /// Number of boundary edges (directed edges without a reverse partner): 0 for a watertight mesh.
    pub fn boundary_edge_count(&self) -> usize {
        let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
        for t in &self.triangles {
            for k in 0..3 {
                *directed.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        directed.keys().filter(|&&(a, b)| !directed.contains_key(&(b, a))).count()
    }

    /// Merges vertices closer than `eps` metres (grid hashing; each vertex joins the first earlier vertex
    /// within `eps`), then drops triangles that became degenerate and vertices no longer used. Use it on
    /// meshes read from "triangle soup" files (STL-like PLY/OBJ with unshared corners) before checking
    /// watertightness.
    pub fn weld_vertices(&self, eps: f64) -> TriMesh {
        let eps = eps.max(f64::MIN_POSITIVE);
        let cell = |p: &Point3<f64>| {
            [(p.x / eps).floor() as i64, (p.y / eps).floor() as i64, (p.z / eps).floor() as i64]
        };
        let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        let mut kept: Vec<Point3<f64>> = Vec::new();
        let mut remap = Vec::with_capacity(self.vertices.len());
        for p in &self.vertices {
            let c = cell(p);
            let mut found = None;
            'search: for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                            for &k in list {
                                if (kept[k as usize] - p).norm() <= eps {
                                    found = Some(k);
                                    break 'search;
                                }
                            }
                        }
                    }
                }
            }
            let idx = found.unwrap_or_else(|| {
                kept.push(*p);
                let k = (kept.len() - 1) as u32;
                grid.entry(c).or_default().push(k);
                k
            });
            remap.push(idx);
        }
        let triangles: Vec<[u32; 3]> = self
            .triangles
            .iter()
            .map(|t| t.map(|i| remap[i as usize]))
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        TriMesh::new(kept, triangles).without_unused_vertices()
    }

    /// The mesh without vertices that no triangle references (indices renumbered, order kept).
    pub fn without_unused_vertices(&self) -> TriMesh {
        let mut new_index = vec![u32::MAX; self.vertices.len()];
        let mut vertices = Vec::new();
        for t in &self.triangles {
            for &i in t {
                if new_index[i as usize] == u32::MAX {
                    new_index[i as usize] = vertices.len() as u32;
                    vertices.push(self.vertices[i as usize]);
                }
            }
        }
        let triangles = self.triangles.iter().map(|t| t.map(|i| new_index[i as usize])).collect();
        TriMesh::new(vertices, triangles)
    }
}

#[cfg(test)]
mod tests {
    use crate::primitives::{cuboid, sphere};
    use crate::TriMesh;
    use nalgebra::Vector3;

    #[test]
    fn closed_box_is_watertight_and_open_box_is_not() {
        let mesh = cuboid(Vector3::new(1.0, 2.0, 3.0));
        assert!(mesh.is_watertight());
        assert_eq!(mesh.boundary_edge_count(), 0);
        let mut open = mesh.clone();
        open.triangles.pop();
        assert!(!open.is_watertight());
        assert_eq!(open.boundary_edge_count(), 3);
    }

    #[test]
    fn inconsistent_winding_is_not_watertight() {
        let mut mesh = cuboid(Vector3::new(1.0, 1.0, 1.0));
        let t = mesh.triangles[0];
        mesh.triangles[0] = [t[0], t[2], t[1]];
        assert!(!mesh.is_watertight());
        assert!(!TriMesh::default().is_watertight());
    }

    #[test]
    fn welding_a_triangle_soup_restores_watertightness() {
        let mesh = sphere(0.1, 16, 8);
        // Unshare every corner, with tiny jitter below the weld tolerance.
        let mut soup = TriMesh::default();
        for (i, t) in mesh.triangles.iter().enumerate() {
            let base = soup.vertices.len() as u32;
            for (k, &v) in t.iter().enumerate() {
                let jitter = 1e-9 * ((i * 3 + k) % 7) as f64;
                soup.vertices.push(mesh.vertices[v as usize] + Vector3::repeat(jitter));
            }
            soup.triangles.push([base, base + 1, base + 2]);
        }
        assert!(!soup.is_watertight());
        let welded = soup.weld_vertices(1e-6);
        assert!(welded.is_watertight());
        assert_eq!(welded.vertices.len(), mesh.vertices.len());
        assert_eq!(welded.triangles.len(), mesh.triangles.len());
    }
}
