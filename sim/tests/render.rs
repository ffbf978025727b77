//! Renderer checks against independent geometry: ray/triangle intersection per pixel.

mod common;

use common::*;
use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use robots::CameraModel;
use sim::render::{render_view, RenderOptions, RenderScene, NO_ITEM};

/// Nearest hit (depth z along the optical axis, item index) of the ray through pixel (u, v), by brute-force
/// Möller-Trumbore over every triangle, in f64.
fn cast(
    scene: &RenderScene,
    cam: &CameraModel,
    t_world_camera: &Isometry3<f64>,
    u: u32,
    v: u32,
) -> Option<(f64, usize)> {
    let xn = cam.pixel_to_normalized(Point2::new(u as f64, v as f64));
    let dir = Vector3::new(xn.x, xn.y, 1.0);
    let mut best: Option<(f64, usize)> = None;
    for (ii, it) in scene.items.iter().enumerate() {
        let t = t_world_camera.inverse() * it.t_world_item;
        for k in 0..it.mesh.num_triangles() {
            let [a, b, c] = it.mesh.triangle(k).map(|p| t * p);
            let (e1, e2) = (b - a, c - a);
            let pv = dir.cross(&e2);
            let det = e1.dot(&pv);
            if det.abs() < 1e-15 {
                continue;
            }
            let tv = -a.coords;
            let bu = tv.dot(&pv) / det;
            let qv = tv.cross(&e1);
            let bv = dir.dot(&qv) / det;
            if bu < 0.0 || bv < 0.0 || bu + bv > 1.0 {
                continue;
            }
            let z = e2.dot(&qv) / det; // dir has z = 1, so the ray parameter is the depth
            if z > 0.05 && best.is_none_or(|(bz, _)| z < bz) {
                best = Some((z, ii));
            }
        }
    }
    best
}

fn look_from(eye: Point3<f64>, target: Point3<f64>) -> Isometry3<f64> {
    // Optical frame: z forward, y down; world up is +z.
    let z = (target - eye).normalize();
    let x = z.cross(&Vector3::z()).normalize();
    let y = z.cross(&x);
    let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(Translation3::from(eye.coords), UnitQuaternion::from_rotation_matrix(&r))
}

#[test]
fn fronto_parallel_plane_has_exact_depth_and_normal() {
    for distorted in [false, true] {
        let cam = small_camera(distorted);
        let s = scene(vec![item("wall", plane(6.0, 3), Isometry3::translation(0.0, 0.0, 1.3), 0, 1)]);
        // Camera at the origin looking along world +z: the plane faces -z... its +z normal points away, but
        // the renderer draws both sides and turns normals towards the camera.
        let b = render_view(&s, &cam, &Isometry3::identity(), &RenderOptions::default());
        for i in 0..b.depth_m.len() {
            assert!((b.depth_m[i] - 1.3).abs() < 1e-6, "pixel {i}: {}", b.depth_m[i]);
            let n = b.normal_camera[i];
            assert!((n[2] + 1.0).abs() < 1e-6 && n[0].abs() < 1e-6);
            assert_eq!(b.instance_id[i], 1);
        }
    }
}

#[test]
fn jittered_heightfield_renders_without_cracks() {
    // 60x60 cells with jittered interior vertices: any crack between triangles would show as a miss.
    let mut m = plane(4.0, 60);
    let mut h = 12345u64;
    for p in m.vertices.iter_mut() {
        h = h.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let r = |s: u32| ((h >> s) & 0xffff) as f64 / 65535.0 - 0.5;
        if p.x.abs() < 1.99 && p.y.abs() < 1.99 {
            p.x += 0.03 * r(16);
            p.y += 0.03 * r(32);
        }
        p.z += 0.05 * r(48);
    }
    let s = scene(vec![item("field", m, Isometry3::translation(0.0, 0.0, 1.5), 0, 1)]);
    for distorted in [false, true] {
        let b =
            render_view(&s, &small_camera(distorted), &Isometry3::identity(), &RenderOptions::depth_only());
        assert_eq!(b.num_hits(), b.depth_m.len(), "cracks in distorted={distorted}");
    }
}

#[test]
fn labels_and_depth_match_independent_ray_casts() {
    let s = scene(vec![
        item("table", cuboid(1.2, 1.0, 0.05), Isometry3::translation(0.0, 0.0, -0.025), 0, 1),
        item(
            "box",
            cuboid(0.12, 0.2, 0.15),
            Isometry3::from_parts(
                Translation3::new(0.05, -0.1, 0.075),
                UnitQuaternion::from_euler_angles(0.0, 0.0, 0.4),
            ),
            1,
            2,
        ),
        item("ball", uv_sphere(0.07, 10), Isometry3::translation(-0.12, 0.15, 0.07), 3, 3),
    ]);
    for distorted in [false, true] {
        let cam = small_camera(distorted);
        let pose = look_from(Point3::new(0.9, 0.3, 0.7), Point3::new(0.0, 0.0, 0.05));
        let b = render_view(&s, &cam, &pose, &RenderOptions::default());
        let mut labelled = [0usize; 4];
        for v in 0..cam.height() {
            for u in 0..cam.width() {
                let i = b.index(u, v);
                match cast(&s, &cam, &pose, u, v) {
                    None => {
                        assert_eq!(b.item[i], NO_ITEM, "({u},{v}) should see nothing");
                        assert_eq!(b.depth_m[i], 0.0);
                    }
                    Some((z, ii)) => {
                        assert_eq!(b.item[i] as usize, ii, "({u},{v}) item");
                        assert_eq!(b.class_id[i], s.items[ii].class_id);
                        assert_eq!(b.instance_id[i], s.items[ii].instance_id);
                        assert!(
                            (b.depth_m[i] as f64 - z).abs() < 1e-5,
                            "({u},{v}) depth {} vs {z}",
                            b.depth_m[i]
                        );
                        labelled[s.items[ii].instance_id as usize] += 1;
                    }
                }
            }
        }
        // The view really contains all three objects.
        assert!(labelled[1] > 500 && labelled[2] > 100 && labelled[3] > 50, "{labelled:?}");
    }
}

#[test]
fn near_clipping_keeps_the_visible_part() {
    // A plane crossing the near plane obliquely: pixels that see it beyond the near plane keep exact depth.
    let cam = small_camera(false);
    let t = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.3),
        UnitQuaternion::from_euler_angles(1.2, 0.0, 0.0),
    );
    let s = scene(vec![item("slab", plane(3.0, 4), t, 0, 1)]);
    let b = render_view(&s, &cam, &Isometry3::identity(), &RenderOptions::default());
    let mut hits = 0;
    for v in 0..cam.height() {
        for u in 0..cam.width() {
            let i = b.index(u, v);
            if let Some((z, _)) = cast(&s, &cam, &Isometry3::identity(), u, v) {
                assert!((b.depth_m[i] as f64 - z).abs() < 1e-5);
                hits += 1;
            } else {
                assert_eq!(b.depth_m[i], 0.0);
            }
        }
    }
    assert!(hits > 100);
}

#[test]
fn shading_follows_lambert() {
    let cam = small_camera(false);
    let mut s = scene(vec![item("wall", plane(6.0, 1), Isometry3::translation(0.0, 0.0, 2.0), 0, 1)]);
    // Light travelling along +z (into the scene) hits the wall, whose normal faces the camera (-z).
    s.lights[0].direction_world = Vector3::z();
    let b = render_view(&s, &cam, &Isometry3::identity(), &RenderOptions::default());
    let expect = 0.6 * (0.3 + 0.7);
    assert!((b.rgb[0][0] - expect).abs() < 1e-5);
    s.lights[0].direction_world = -Vector3::z();
    let b = render_view(&s, &cam, &Isometry3::identity(), &RenderOptions::default());
    assert!((b.rgb[0][0] - 0.6 * 0.3).abs() < 1e-5);
}

#[test]
fn rendering_is_deterministic() {
    let s = scene(vec![
        item("ball", uv_sphere(0.2, 24), Isometry3::translation(0.0, 0.0, 1.0), 3, 1),
        item("ball2", uv_sphere(0.2, 24), Isometry3::translation(0.1, 0.0, 1.0), 3, 2),
    ]);
    let cam = kinect_ir_pinhole();
    let a = render_view(&s, &cam, &Isometry3::identity(), &RenderOptions::default());
    let b = render_view(&s, &cam, &Isometry3::identity(), &RenderOptions::default());
    assert_eq!(a, b);
}
