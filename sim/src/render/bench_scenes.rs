//! Benchmark scenes shared by `dsr bench render` and the criterion bench, matching the Open3D peer
//! (`shared/peers/bench_raycast.py`) so that the frame rates are comparable: a 20,000-triangle torus
//! (R = 0.15 m, r = 0.05 m, 100 x 100 segments) at the origin, optionally with a 10 m x 10 m backdrop
//! plane 0.4 m below it, seen from 1 m on an orbit (azimuth 0..90°, elevation 40..60°).

use std::f64::consts::PI;
use std::sync::Arc;

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robots::{CameraModel, Intrinsics};
use scenes::TriMesh;

use super::{DirectionalLight, RenderItem, RenderScene};

/// A torus around the z axis: tube centre radius `major_m`, tube radius `minor_m`, `radial` segments around
/// z and `tubular` around the tube (2·radial·tubular triangles), outward CCW.
pub fn torus(major_m: f64, minor_m: f64, radial: usize, tubular: usize) -> TriMesh {
    let mut v = Vec::with_capacity(radial * tubular);
    for i in 0..radial {
        let a = 2.0 * PI * i as f64 / radial as f64;
        for j in 0..tubular {
            let b = 2.0 * PI * j as f64 / tubular as f64;
            let rr = major_m + minor_m * b.cos();
            v.push(Point3::new(rr * a.cos(), rr * a.sin(), minor_m * b.sin()));
        }
    }
    let idx = |i: usize, j: usize| ((i % radial) * tubular + (j % tubular)) as u32;
    let mut t = Vec::with_capacity(2 * radial * tubular);
    for i in 0..radial {
        for j in 0..tubular {
            t.push([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)]);
            t.push([idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)]);
        }
    }
    TriMesh::new(v, t)
}

/// A square of side `2·half_m` centred on the origin in the xy plane, facing +z (two triangles).
pub fn square(half_m: f64) -> TriMesh {
    let h = half_m;
    TriMesh::new(
        vec![
            Point3::new(-h, -h, 0.0),
            Point3::new(h, -h, 0.0),
            Point3::new(h, h, 0.0),
            Point3::new(-h, h, 0.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    )
}

/// The peer's scene: the torus alone, or with the backdrop plane at z = -0.4 m.
pub fn torus_scene(with_backdrop: bool) -> RenderScene {
    let mut items = vec![RenderItem {
        name: "torus".into(),
        mesh: Arc::new(torus(0.15, 0.05, 100, 100)),
        t_world_item: Isometry3::identity(),
        class_id: 1,
        instance_id: 1,
        color: [0.7, 0.6, 0.5],
        texture: None,
        is_robot: false,
        backface_culling: true,
    }];
    if with_backdrop {
        items.push(RenderItem {
            name: "backdrop".into(),
            mesh: Arc::new(square(5.0)),
            t_world_item: Isometry3::translation(0.0, 0.0, -0.4),
            class_id: 0,
            instance_id: 2,
            color: [0.5; 3],
            texture: None,
            is_robot: false,
            backface_culling: false,
        });
    }
    RenderScene {
        items,
        ambient: 0.3,
        lights: vec![DirectionalLight {
            direction_world: Vector3::new(0.3, 0.2, -1.0),
            intensity: 0.7,
            color: [1.0; 3],
        }],
        background_rgb: [0.0; 3],
    }
}

/// The peer's pinhole camera: fx = fy = 580 px, principal point at the image centre.
pub fn peer_camera(width: u32, height: u32) -> CameraModel {
    CameraModel::pinhole(Intrinsics {
        width,
        height,
        fx: 580.0,
        fy: 580.0,
        cx: width as f64 / 2.0,
        cy: height as f64 / 2.0,
    })
}

/// `T_world_camera` of an optical camera at `eye` looking at `target` (world up +z).
pub fn look_at(eye: Point3<f64>, target: Point3<f64>) -> Isometry3<f64> {
    let z = (target - eye).normalize();
    let mut x = z.cross(&Vector3::z());
    if x.norm() < 1e-9 {
        x = z.cross(&Vector3::y());
    }
    let x = x.normalize();
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(Translation3::from(eye.coords), UnitQuaternion::from_rotation_matrix(&r))
}

/// `n` seeded camera poses 1 m from the origin (azimuth sweeping 0..90°, elevation 40..60°), looking at it.
pub fn orbit_poses(n: usize, seed: u64) -> Vec<Isometry3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let az = PI / 2.0 * i as f64 / (n.max(2) - 1) as f64 + rng.random_range(-0.01..0.01);
            let el = 50f64.to_radians() + rng.random_range(-10f64.to_radians()..10f64.to_radians());
            let eye = Point3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            look_at(eye, Point3::origin())
        })
        .collect()
}
