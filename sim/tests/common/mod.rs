//! Small meshes and cameras shared by the integration tests (independent of the scenes crate's builders, so
//! the tests check the renderer against geometry they construct themselves).
#![allow(dead_code)]

use std::sync::Arc;

use nalgebra::{Isometry3, Point3};
use robots::{CameraModel, Distortion, Intrinsics};
use scenes::TriMesh;
use sim::render::{RenderItem, RenderScene};

/// An axis-aligned box centred on the origin, outward CCW triangles.
pub fn cuboid(sx: f64, sy: f64, sz: f64) -> TriMesh {
    let (x, y, z) = (sx / 2.0, sy / 2.0, sz / 2.0);
    let v = vec![
        Point3::new(-x, -y, -z),
        Point3::new(x, -y, -z),
        Point3::new(x, y, -z),
        Point3::new(-x, y, -z),
        Point3::new(-x, -y, z),
        Point3::new(x, -y, z),
        Point3::new(x, y, z),
        Point3::new(-x, y, z),
    ];
    let t = vec![
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ];
    TriMesh::new(v, t)
}

/// A UV sphere of radius `r` with `n` latitude bands and `2n` longitude segments.
pub fn uv_sphere(r: f64, n: usize) -> TriMesh {
    let mut v = vec![Point3::new(0.0, 0.0, r)];
    for i in 1..n {
        let th = std::f64::consts::PI * i as f64 / n as f64;
        for j in 0..2 * n {
            let ph = std::f64::consts::PI * j as f64 / n as f64;
            v.push(Point3::new(r * th.sin() * ph.cos(), r * th.sin() * ph.sin(), r * th.cos()));
        }
    }
    v.push(Point3::new(0.0, 0.0, -r));
    let m = 2 * n as u32;
    let ring = |i: u32, j: u32| 1 + (i - 1) * m + (j % m);
    let south = v.len() as u32 - 1;
    let mut t = Vec::new();
    for j in 0..m {
        t.push([0, ring(1, j), ring(1, j + 1)]);
    }
    for i in 1..n as u32 - 1 {
        for j in 0..m {
            t.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)]);
            t.push([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
        }
    }
    for j in 0..m {
        t.push([south, ring(n as u32 - 1, j + 1), ring(n as u32 - 1, j)]);
    }
    TriMesh::new(v, t)
}

/// A square of side `size` in the item's xy plane, facing +z, split into `n` x `n` cells.
pub fn plane(size: f64, n: usize) -> TriMesh {
    let mut v = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            v.push(Point3::new(size * (j as f64 / n as f64 - 0.5), size * (i as f64 / n as f64 - 0.5), 0.0));
        }
    }
    let mut t = Vec::new();
    let w = n as u32 + 1;
    for i in 0..n as u32 {
        for j in 0..n as u32 {
            let a = i * w + j;
            t.push([a, a + 1, a + w + 1]);
            t.push([a, a + w + 1, a + w]);
        }
    }
    TriMesh::new(v, t)
}

/// A render item with the given labels.
pub fn item(
    name: &str,
    mesh: TriMesh,
    t_world_item: Isometry3<f64>,
    class_id: u8,
    instance_id: u16,
) -> RenderItem {
    RenderItem {
        name: name.to_string(),
        mesh: Arc::new(mesh.clone()),
        t_world_item,
        class_id,
        instance_id,
        color: [0.6, 0.5, 0.4],
        texture: None,
        is_robot: false,
        backface_culling: sim::render::is_closed(&mesh),
    }
}

/// A scene of items with one light.
pub fn scene(items: Vec<RenderItem>) -> RenderScene {
    RenderScene {
        items,
        ambient: 0.3,
        lights: vec![sim::render::DirectionalLight {
            direction_world: nalgebra::Vector3::new(0.2, 0.3, 1.0),
            intensity: 0.7,
            color: [1.0; 3],
        }],
        background_rgb: [0.0; 3],
    }
}

/// A small camera with Kinect-like distortion (scaled intrinsics).
pub fn small_camera(distorted: bool) -> CameraModel {
    CameraModel {
        intrinsics: Intrinsics { width: 96, height: 72, fx: 87.4, fy: 87.3, cx: 47.4, cy: 36.6 },
        distortion: if distorted {
            Distortion { k1: -0.16, k2: 0.32, p1: 0.002, p2: -0.0015, k3: -0.1 }
        } else {
            Distortion::NONE
        },
    }
}

/// The Kinect1 IR camera's published intrinsics, without distortion.
pub fn kinect_ir_pinhole() -> CameraModel {
    CameraModel::pinhole(Intrinsics {
        width: 640,
        height: 480,
        fx: 582.93,
        fy: 582.27,
        cx: 316.09,
        cy: 244.28,
    })
}
