//! Small procedural meshes and synthetic views for unit tests.

use crate::candidates::{look_at_rotation, render_visible, PreparedMesh, ViewCamera};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use scenes::TriMesh;

/// An axis-aligned box (outward CCW faces).
pub fn box_mesh(lo: Point3<f64>, hi: Point3<f64>) -> TriMesh {
    let v = |x: usize, y: usize, z: usize| {
        Point3::new(
            if x == 1 { hi.x } else { lo.x },
            if y == 1 { hi.y } else { lo.y },
            if z == 1 { hi.z } else { lo.z },
        )
    };
    let vertices: Vec<Point3<f64>> = (0..8).map(|i| v(i & 1, (i >> 1) & 1, (i >> 2) & 1)).collect();
    // index = x + 2y + 4z
    let quads = [
        [0, 2, 3, 1], // z = lo (normal -z)
        [4, 5, 7, 6], // z = hi
        [0, 1, 5, 4], // y = lo
        [2, 6, 7, 3], // y = hi
        [0, 4, 6, 2], // x = lo
        [1, 3, 7, 5], // x = hi
    ];
    let mut triangles = Vec::new();
    for q in quads {
        triangles.push([q[0], q[1], q[2]]);
        triangles.push([q[0], q[2], q[3]]);
    }
    TriMesh::new(vertices, triangles)
}

/// An asymmetric part (~0.25 m): a base block, a tower and a side arm, origin at the base's bottom centre, +z up.
pub fn part_mesh() -> TriMesh {
    let mut m = box_mesh(Point3::new(-0.10, -0.06, 0.0), Point3::new(0.10, 0.06, 0.05));
    m.append(&box_mesh(Point3::new(0.02, -0.06, 0.05), Point3::new(0.09, 0.0, 0.16)));
    m.append(&box_mesh(Point3::new(-0.10, 0.01, 0.05), Point3::new(-0.02, 0.05, 0.09)));
    m
}

/// A camera pose looking at `target` from `eye` (world frame, z up).
pub fn look_at(eye: Point3<f64>, target: Point3<f64>) -> Isometry3<f64> {
    let r = look_at_rotation(&(target - eye), &Vector3::z());
    Isometry3::from_parts(Translation3::from(eye.coords), UnitQuaternion::from_rotation_matrix(&r))
}

/// The visible surface of `mesh` at `t_camera_object`, seen by a 640x480 f = 525 camera, in the camera frame,
/// with Gaussian noise of `sigma_m` along each axis.
pub fn view_points(
    mesh: &TriMesh,
    t_camera_object: &Isometry3<f64>,
    sigma_m: f64,
    seed: u64,
) -> Vec<Point3<f64>> {
    let pm = PreparedMesh::new("test", mesh).unwrap();
    let cam = ViewCamera { width: 640, height: 480, focal_px: 525.0 };
    let s = render_visible(&pm, &t_camera_object.inverse(), &cam);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = Normal::new(0.0, sigma_m.max(1e-12)).unwrap();
    s.points
        .iter()
        .map(|p| {
            let q = t_camera_object * p;
            Point3::new(q.x + n.sample(&mut rng), q.y + n.sample(&mut rng), q.z + n.sample(&mut rng))
        })
        .collect()
}
