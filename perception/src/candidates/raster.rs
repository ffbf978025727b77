//! A z-buffer rasteriser that returns the mesh surface visible through each pixel of a pinhole camera.
//!
//! Each covered pixel yields the exact intersection of its centre ray with the nearest triangle (depth is
//! interpolated as 1/z, which is exact for planar triangles under perspective), so the result equals ray casting
//! the mesh at that resolution.

use super::CandidateError;
use nalgebra::{Isometry3, Point3, Vector3};
use scenes::TriMesh;
use serde::{Deserialize, Serialize};

/// A mesh checked and prepared for rendering: finite vertices, valid indices, per-face outward unit normals.
#[derive(Clone, Debug)]
pub struct PreparedMesh {
    /// Name used in errors.
    pub name: String,
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
    normals: Vec<Vector3<f64>>,
    centre: Point3<f64>,
    radius: f64,
}

impl PreparedMesh {
    /// Validates `mesh` (object frame, metres). Degenerate (zero-area) triangles are kept out of rendering.
    pub fn new(name: &str, mesh: &TriMesh) -> Result<Self, CandidateError> {
        let name = name.to_string();
        if mesh.triangles.is_empty() {
            return Err(CandidateError::NoFaces { name });
        }
        if let Some(v) = mesh.vertices.iter().position(|p| !p.coords.iter().all(|c| c.is_finite())) {
            return Err(CandidateError::NonFiniteVertex { name, vertex: v });
        }
        let nv = mesh.vertices.len();
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= nv) {
                return Err(CandidateError::BadIndex { name, triangle: t, vertex: bad, vertices: nv });
            }
        }
        let mut triangles = Vec::with_capacity(mesh.triangles.len());
        let mut normals = Vec::with_capacity(mesh.triangles.len());
        for (i, tri) in mesh.triangles.iter().enumerate() {
            let n = mesh.face_normal(i);
            if n.norm_squared() > 0.5 {
                triangles.push(*tri);
                normals.push(n);
            }
        }
        if triangles.is_empty() {
            return Err(CandidateError::Degenerate { name });
        }
        let (lo, hi) = mesh.aabb().ok_or_else(|| CandidateError::NoFaces { name: name.clone() })?;
        let centre = nalgebra::center(&lo, &hi);
        let radius = mesh.vertices.iter().map(|p| (p - centre).norm()).fold(0.0, f64::max);
        Ok(Self { name, vertices: mesh.vertices.clone(), triangles, normals, centre, radius })
    }

    /// Centre of the mesh's bounding box, object frame.
    pub fn centre(&self) -> Point3<f64> {
        self.centre
    }

    /// Radius of the sphere about [`PreparedMesh::centre`] that holds every vertex, metres.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Corners of (non-degenerate) triangle `i`, object frame.
    pub fn triangle(&self, i: usize) -> [Point3<f64>; 3] {
        let t = self.triangles[i];
        [self.vertices[t[0] as usize], self.vertices[t[1] as usize], self.vertices[t[2] as usize]]
    }

    /// Outward unit normal of (non-degenerate) triangle `i`, object frame.
    pub fn face_normal(&self, i: usize) -> Vector3<f64> {
        self.normals[i]
    }

    /// Number of (non-degenerate) triangles rendered.
    pub fn num_triangles(&self) -> usize {
        self.triangles.len()
    }
}

/// A square-pixel pinhole camera without distortion, principal point at the image centre.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewCamera {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length, pixels.
    pub focal_px: f64,
}

impl ViewCamera {
    /// This camera at `t_object_view` (its pose in the object frame) as the view of a projective ICP
    /// association ([`crate::icp::IcpTarget::with_view`]) of what it rendered.
    pub fn projective(&self, t_object_view: &Isometry3<f64>) -> crate::icp::ProjectiveView {
        crate::icp::ProjectiveView {
            t_target_view: *t_object_view,
            width: self.width,
            height: self.height,
            focal_px: self.focal_px,
            cx_px: self.cx(),
            cy_px: self.cy(),
        }
    }

    fn cx(&self) -> f64 {
        (self.width as f64 - 1.0) * 0.5
    }
    fn cy(&self) -> f64 {
        (self.height as f64 - 1.0) * 0.5
    }
}

/// The surface seen by one render, in the object frame.
#[derive(Clone, Debug, Default)]
pub struct VisibleSurface {
    /// One point per covered pixel, object frame, metres.
    pub points: Vec<Point3<f64>>,
    /// Outward unit face normal at each point, object frame.
    pub normals: Vec<Vector3<f64>>,
}

/// Renders `mesh` from a camera at `t_object_view` (the camera's pose in the object frame; optical convention)
/// and returns the visible surface points and normals in the object frame, one per covered pixel.
/// Triangles with a vertex closer than 1 mm to the camera plane are skipped (no near-plane clipping), and so are
/// back faces (the mesh's triangles are CCW seen from outside, as [`scenes::TriMesh`] promises).
pub fn render_visible(
    mesh: &PreparedMesh,
    t_object_view: &Isometry3<f64>,
    camera: &ViewCamera,
) -> VisibleSurface {
    let t_view_object = t_object_view.inverse();
    let (w, h) = (camera.width as usize, camera.height as usize);
    let (f, cx, cy) = (camera.focal_px, camera.cx(), camera.cy());
    let pv: Vec<Point3<f64>> = mesh.vertices.iter().map(|p| t_view_object * p).collect();
    let mut inv_z = vec![0.0f64; w * h];
    let mut tri_of = vec![u32::MAX; w * h];
    const NEAR: f64 = 1e-3;
    for (ti, tri) in mesh.triangles.iter().enumerate() {
        let a = pv[tri[0] as usize];
        let b = pv[tri[1] as usize];
        let c = pv[tri[2] as usize];
        if a.z < NEAR || b.z < NEAR || c.z < NEAR {
            continue;
        }
        // Back faces (outward normal pointing away from the camera at the origin) are never the visible
        // surface of a consistently oriented mesh: skip them before rasterising (about half the triangles).
        if (b - a).cross(&(c - a)).dot(&a.coords) >= 0.0 {
            continue;
        }
        let s = |p: &Point3<f64>| (f * p.x / p.z + cx, f * p.y / p.z + cy, 1.0 / p.z);
        let (ax, ay, aw) = s(&a);
        let (bx, by, bw) = s(&b);
        let (cx2, cy2, cw) = s(&c);
        let area = (bx - ax) * (cy2 - ay) - (by - ay) * (cx2 - ax);
        if area.abs() < 1e-12 {
            continue;
        }
        let u0 = ax.min(bx).min(cx2).ceil().max(0.0);
        let u1 = ax.max(bx).max(cx2).floor().min(w as f64 - 1.0);
        let v0 = ay.min(by).min(cy2).ceil().max(0.0);
        let v1 = ay.max(by).max(cy2).floor().min(h as f64 - 1.0);
        if u0 > u1 || v0 > v1 {
            continue;
        }
        let inv_area = 1.0 / area;
        for v in v0 as usize..=v1 as usize {
            let py = v as f64;
            for u in u0 as usize..=u1 as usize {
                let px = u as f64;
                // Barycentric weights from signed sub-areas; the same sign as `area` means inside.
                let l0 = ((bx - px) * (cy2 - py) - (by - py) * (cx2 - px)) * inv_area;
                let l1 = ((cx2 - px) * (ay - py) - (cy2 - py) * (ax - px)) * inv_area;
                let l2 = 1.0 - l0 - l1;
                if l0 < 0.0 || l1 < 0.0 || l2 < 0.0 {
                    continue;
                }
                let iz = l0 * aw + l1 * bw + l2 * cw;
                let k = v * w + u;
                if iz > inv_z[k] {
                    inv_z[k] = iz;
                    tri_of[k] = ti as u32;
                }
            }
        }
    }
    let mut out = VisibleSurface::default();
    for (k, &ti) in tri_of.iter().enumerate() {
        if ti == u32::MAX {
            continue;
        }
        let z = 1.0 / inv_z[k];
        let (u, v) = ((k % w) as f64, (k / w) as f64);
        let p_view = Point3::new((u - cx) / f * z, (v - cy) / f * z, z);
        out.points.push(t_object_view * p_view);
        out.normals.push(mesh.normals[ti as usize]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_shapes::{box_mesh, look_at};

    #[test]
    fn front_view_of_a_box_sees_only_its_front_face_at_the_right_density() {
        let mesh =
            PreparedMesh::new("box", &box_mesh(Point3::new(-0.1, -0.1, -0.1), Point3::new(0.1, 0.1, 0.1)))
                .unwrap();
        // Camera 1 m in front of the +x face, looking along -x.
        let t_object_view = look_at(Point3::new(1.1, 0.0, 0.0), Point3::origin());
        let cam = ViewCamera { width: 250, height: 250, focal_px: 500.0 };
        let s = render_visible(&mesh, &t_object_view, &cam);
        assert!(
            s.points.iter().all(|p| (p.x - 0.1).abs() < 1e-9),
            "every visible point is on the x = 0.1 face"
        );
        assert!(s.normals.iter().all(|n| (n - Vector3::x()).norm() < 1e-12));
        // The face spans 0.2 m at 1 m: 0.2 * 500 = 100 px on a side.
        let n = s.points.len() as f64;
        assert!((n - 100.0 * 100.0).abs() < 300.0, "{n} points");
    }

    #[test]
    fn mesh_without_faces_or_with_nan_is_rejected() {
        let empty = TriMesh::new(vec![Point3::origin()], vec![]);
        assert!(matches!(PreparedMesh::new("e", &empty), Err(CandidateError::NoFaces { .. })));
        let mut nan = box_mesh(Point3::origin(), Point3::new(1.0, 1.0, 1.0));
        nan.vertices[3].x = f64::NAN;
        assert!(matches!(
            PreparedMesh::new("n", &nan),
            Err(CandidateError::NonFiniteVertex { vertex: 3, .. })
        ));
        let bad = TriMesh::new(vec![Point3::origin()], vec![[0, 1, 2]]);
        assert!(matches!(PreparedMesh::new("b", &bad), Err(CandidateError::BadIndex { .. })));
    }
}
