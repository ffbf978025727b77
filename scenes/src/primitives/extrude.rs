//! Prisms from 2-D polygons, and the ear-clipping triangulation they need.

use crate::TriMesh;
use nalgebra::Point3;

/// Extrudes a simple polygon (x, y points in metres, either orientation, convex or not, no repeated
/// closing point) from z = `z0` to z = `z1` (z1 > z0) into a closed prism.
pub fn extrude(polygon: &[[f64; 2]], z0: f64, z1: f64) -> TriMesh {
    let mut poly: Vec<[f64; 2]> = polygon.to_vec();
    if signed_area(&poly) < 0.0 {
        poly.reverse();
    }
    let n = poly.len() as u32;
    let mut vertices: Vec<Point3<f64>> = poly.iter().map(|p| Point3::new(p[0], p[1], z0)).collect();
    vertices.extend(poly.iter().map(|p| Point3::new(p[0], p[1], z1)));
    let mut triangles = Vec::new();
    for t in triangulate_polygon(&poly) {
        triangles.push([t[0] + n, t[1] + n, t[2] + n]); // top, CCW seen from +z
        triangles.push([t[0], t[2], t[1]]); // bottom, reversed
    }
    for i in 0..n {
        let k = (i + 1) % n;
        triangles.push([i, k, k + n]);
        triangles.push([i, k + n, i + n]);
    }
    TriMesh::new(vertices, triangles)
}

/// Twice-signed area / 2 (shoelace): positive for counter-clockwise polygons.
fn signed_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n).map(|i| poly[i][0] * poly[(i + 1) % n][1] - poly[(i + 1) % n][0] * poly[i][1]).sum::<f64>() / 2.0
}

/// Triangulates a simple polygon by ear clipping (O(n²), fine for the outlines used here). Returns index
/// triples into `polygon`, counter-clockwise when the polygon is. A degenerate polygon that has no ear left
/// is finished as a fan rather than looping forever.
pub fn triangulate_polygon(polygon: &[[f64; 2]]) -> Vec<[u32; 3]> {
    let ccw = signed_area(polygon) >= 0.0;
    let mut idx: Vec<usize> = (0..polygon.len()).collect();
    if !ccw {
        idx.reverse();
    }
    let cross =
        |a: [f64; 2], b: [f64; 2], c: [f64; 2]| (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    let mut out = Vec::new();
    while idx.len() > 3 {
        let m = idx.len();
        let ear = (0..m).find(|&i| {
            let (a, b, c) = (polygon[idx[(i + m - 1) % m]], polygon[idx[i]], polygon[idx[(i + 1) % m]]);
            if cross(a, b, c) <= 1e-18 {
                return false;
            }
            // No other remaining vertex inside or on the candidate ear.
            idx.iter().all(|&j| {
                let p = polygon[j];
                if p == a || p == b || p == c {
                    return true;
                }
                !(cross(a, b, p) >= 0.0 && cross(b, c, p) >= 0.0 && cross(c, a, p) >= 0.0)
            })
        });
        let Some(i) = ear else { break };
        out.push([idx[(i + m - 1) % m], idx[i], idx[(i + 1) % m]]);
        idx.remove(i);
    }
    for k in 1..idx.len().saturating_sub(1) {
        out.push([idx[0], idx[k], idx[k + 1]]);
    }
    let mut tris: Vec<[u32; 3]> = out.into_iter().map(|t| t.map(|v| v as u32)).collect();
    if !ccw {
        for t in &mut tris {
            t.swap(1, 2);
        }
    }
    tris
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_convex_polygon_extrudes_to_a_watertight_prism() {
        // An L shape of area 3 (clockwise on purpose).
        let l = [[0.0, 0.0], [0.0, 2.0], [1.0, 2.0], [1.0, 1.0], [2.0, 1.0], [2.0, 0.0]];
        let tris = triangulate_polygon(&l);
        assert_eq!(tris.len(), 4);
        let mesh = extrude(&l, 0.0, 0.5);
        assert!(mesh.is_watertight());
        assert!((mesh.signed_volume() - 1.5).abs() < 1e-12);
    }
}
