//! Kinect1 simulator checks: noise statistics against the model, projector shadows, ideal mode,
//! label exactness in both cameras and determinism.

mod common;

use common::*;
use nalgebra::{Isometry3, Point2, Vector3};
use robots::sensor::JointState;
use robots::Kinect1Rig;
use sim::kinect::{expected_sigma_z, Kinect1Sim, NoiseParams};
use sim::render::RenderScene;

fn wall(z: f64) -> RenderScene {
    // A 12 m square facing the camera (its own +z normal points away; both sides render).
    scene(vec![item("wall", plane(12.0, 2), Isometry3::translation(0.0, 0.0, z), 0, 1)])
}

fn capture(
    sim: &Kinect1Sim,
    s: &RenderScene,
    index: u64,
) -> (robots::sensor::Frame, robots::sensor::FrameTruth) {
    sim.capture(s, &Isometry3::identity(), index, 0.0, JointState::default())
}

#[test]
fn plane_depth_mean_and_sigma_match_the_model() {
    let rig = Kinect1Rig::nominal().perturbed(3);
    let sim = Kinect1Sim::new(rig, NoiseParams::default(), 11);
    for z in [0.8, 1.5, 3.0] {
        let (f, _) = capture(&sim, &wall(z), 0);
        // The central region, where the view ray is within ~12° of the wall normal.
        let (mut n, mut sum, mut sum2) = (0usize, 0.0f64, 0.0f64);
        for v in 180..300 {
            for u in 220..420 {
                let d = f.depth_mm.get_pixel(u, v)[0];
                assert!(d > 0, "hole at ({u},{v}) on a plain wall at {z} m");
                let e = d as f64 / 1000.0 - z;
                n += 1;
                sum += e;
                sum2 += e * e;
            }
        }
        let mean = sum / n as f64;
        let sigma = (sum2 / n as f64 - mean * mean).sqrt();
        let expected = expected_sigma_z(&sim.params, z, 0.0, rig.ir.intrinsics.fx, rig.baseline_m());
        eprintln!(
            "z = {z} m: mean error {:.3} mm, sigma {:.3} mm, expected {:.3} mm",
            mean * 1e3,
            sigma * 1e3,
            expected * 1e3
        );
        assert!(mean.abs() < 0.001, "z = {z}: mean error {mean} m");
        assert!(
            (sigma / expected - 1.0).abs() < 0.15,
            "z = {z}: measured sigma {sigma} m, expected {expected} m"
        );
    }
}

#[test]
fn ideal_mode_is_exact_to_the_millimetre_and_has_no_holes_in_range() {
    let sim = Kinect1Sim::new(Kinect1Rig::nominal(), NoiseParams::ideal(), 0);
    let (f, _) = capture(&sim, &wall(2.0), 0);
    assert!(f.depth_mm.pixels().all(|p| p[0] == 2000));
    // Beyond the range limit: invalid everywhere.
    let (f, _) = capture(&sim, &wall(4.5), 0);
    assert!(f.depth_mm.pixels().all(|p| p[0] == 0));
}

/// A box 1 m in front of the IR camera with a wall behind it at 1.5 m.
fn box_before_wall() -> RenderScene {
    scene(vec![
        item("wall", plane(12.0, 2), Isometry3::translation(0.0, 0.0, 1.5), 0, 1),
        item("box", cuboid(0.2, 0.2, 0.2), Isometry3::translation(0.0, 0.0, 1.0), 1, 2),
    ])
}

#[test]
fn projector_shadow_falls_on_the_side_away_from_the_projector() {
    let rig = Kinect1Rig::nominal();
    // The projector sits on the +x side of the IR camera (image right); its shadow must fall to the left.
    assert!(rig.t_ir_projector.translation.x > 0.0);
    let sim = Kinect1Sim::new(rig, NoiseParams::default(), 5);
    let (f, truth) = capture(&sim, &box_before_wall(), 0);
    // Expected shadow width on the wall: f·b·(1/z_box_front − 1/z_wall) ≈ 582.9·0.075·(1/0.9 − 1/1.5) px.
    let width = rig.ir.intrinsics.fx * rig.baseline_m() * (1.0 / 0.9 - 1.0 / 1.5);
    assert!(width > 15.0);
    let (mut left_invalid, mut right_invalid, mut total) = (0, 0, 0);
    for v in 200..290 {
        let row: Vec<u8> = (0..640).map(|u| truth.labels_ir.get_pixel(u, v)[0]).collect();
        let Some(first) = row.iter().position(|&c| c == 1) else { continue };
        let last = row.iter().rposition(|&c| c == 1).unwrap();
        let band = (width * 0.7) as u32;
        for k in 3..band {
            total += 1;
            left_invalid += (f.depth_mm.get_pixel(first as u32 - k, v)[0] == 0) as usize;
            right_invalid += (f.depth_mm.get_pixel(last as u32 + k, v)[0] == 0) as usize;
        }
    }
    assert!(total > 500);
    assert!(left_invalid as f64 > 0.95 * total as f64, "left band: {left_invalid}/{total} invalid");
    assert!((right_invalid as f64) < 0.05 * total as f64, "right band: {right_invalid}/{total} invalid");
    // And the wall far from the box is valid.
    assert!(f.depth_mm.get_pixel(600, 240)[0] > 0);
}

#[test]
fn labels_match_independent_silhouettes_in_both_cameras() {
    let rig = Kinect1Rig::nominal().perturbed(8);
    let sim = Kinect1Sim::new(rig, NoiseParams::ideal(), 0);
    let s = scene(vec![
        item(
            "box",
            cuboid(0.15, 0.1, 0.12),
            Isometry3::new(Vector3::new(-0.08, 0.03, 0.9), Vector3::new(0.3, 0.5, 0.1)),
            1,
            1,
        ),
        item("ball", uv_sphere(0.06, 8), Isometry3::translation(0.1, -0.05, 0.8), 3, 2),
    ]);
    let t_world_ir = Isometry3::identity();
    let (frame, truth) = sim.capture(&s, &t_world_ir, 0, 0.0, JointState::default());
    for (cam, pose, labels) in
        [(rig.ir, t_world_ir, &truth.labels_ir), (rig.rgb, t_world_ir * rig.t_ir_rgb, &truth.labels_rgb)]
    {
        let mut seen = [0usize; 4];
        let t_camera_world = pose.inverse();
        for v in 0..cam.height() {
            for u in 0..cam.width() {
                let xn = cam.pixel_to_normalized(Point2::new(u as f64, v as f64));
                let dir = Vector3::new(xn.x, xn.y, 1.0);
                // Nearest hit over both meshes, brute force.
                let mut best = (f64::MAX, 0u8);
                for it in &s.items {
                    let t = t_camera_world * it.t_world_item;
                    for k in 0..it.mesh.num_triangles() {
                        let [a, b, c] = it.mesh.triangle(k).map(|p| t * p);
                        if let Some(z) = ray_triangle(&dir, &a.coords, &b.coords, &c.coords) {
                            if z < best.0 {
                                best = (z, it.class_id);
                            }
                        }
                    }
                }
                let got = labels.get_pixel(u, v)[0];
                assert_eq!(got, best.1, "label at ({u},{v})");
                seen[got as usize] += 1;
            }
        }
        assert!(seen[1] > 1000 && seen[3] > 1000, "{seen:?}");
    }
    // The ideal depth agrees with the labels: valid exactly where an object is seen within range.
    for (p, l) in frame.depth_mm.pixels().zip(truth.labels_ir.pixels()) {
        assert_eq!(p[0] > 0, l[0] > 0);
    }
}

/// Möller-Trumbore from the camera centre along `dir` (z component 1): the depth of the hit.
fn ray_triangle(dir: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let pv = dir.cross(&e2);
    let det = e1.dot(&pv);
    if det.abs() < 1e-15 {
        return None;
    }
    let tv = -a;
    let bu = tv.dot(&pv) / det;
    let qv = tv.cross(&e1);
    let bv = dir.dot(&qv) / det;
    if bu < 0.0 || bv < 0.0 || bu + bv > 1.0 {
        return None;
    }
    Some(e2.dot(&qv) / det).filter(|&z| z > 0.05)
}

#[test]
fn same_seed_same_bytes_and_different_seed_different_noise() {
    let rig = Kinect1Rig::nominal().perturbed(1);
    let s = box_before_wall();
    let a = capture(&Kinect1Sim::new(rig, NoiseParams::default(), 42), &s, 3).0;
    let b = capture(&Kinect1Sim::new(rig, NoiseParams::default(), 42), &s, 3).0;
    assert_eq!(a.depth_mm.as_raw(), b.depth_mm.as_raw());
    assert_eq!(a.rgb.as_raw(), b.rgb.as_raw());
    let c = capture(&Kinect1Sim::new(rig, NoiseParams::default(), 43), &s, 3).0;
    assert_ne!(a.depth_mm.as_raw(), c.depth_mm.as_raw());
    assert_ne!(a.rgb.as_raw(), c.rgb.as_raw());
    // A different frame of the same sequence draws different noise too.
    let d = capture(&Kinect1Sim::new(rig, NoiseParams::default(), 42), &s, 4).0;
    assert_ne!(a.depth_mm.as_raw(), d.depth_mm.as_raw());
}

#[test]
fn oblique_surfaces_lose_depth_beyond_the_incidence_limit() {
    // A plane tilted 80° about the camera x axis, seen at incidence angles from about 58° to 100°.
    let rig = Kinect1Rig::nominal();
    let sim = Kinect1Sim::new(rig, NoiseParams::default(), 2);
    let t = Isometry3::new(Vector3::new(0.0, 0.0, 1.5), Vector3::new(80f64.to_radians(), 0.0, 0.0));
    let s = scene(vec![item("floor", plane(6.0, 2), t, 0, 1)]);
    let (f, _, views) = sim.capture_with_views(&s, &Isometry3::identity(), 0, 0.0, JointState::default());
    let (mut steep, mut steep_valid, mut mild, mut mild_valid) = (0, 0, 0, 0);
    for v in 5..475u32 {
        for u in 5..635u32 {
            let i = views.ir.index(u, v);
            let z = views.ir.depth_m[i] as f64;
            if !(0.6..=3.8).contains(&z) {
                continue;
            }
            let xn = rig.ir.pixel_to_normalized(Point2::new(u as f64, v as f64));
            let ray = Vector3::new(xn.x, xn.y, 1.0).normalize();
            let n = views.ir.normal_camera[i];
            let theta =
                (ray.dot(&Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64))).abs().acos().to_degrees();
            let valid = f.depth_mm.get_pixel(u, v)[0] > 0;
            if theta > 81.0 {
                steep += 1;
                steep_valid += valid as usize;
            } else if theta < 75.0 {
                mild += 1;
                mild_valid += valid as usize;
            }
        }
    }
    assert!(steep > 5000 && mild > 5000, "{steep} {mild}");
    assert_eq!(steep_valid, 0);
    assert!(mild_valid as f64 > 0.95 * mild as f64, "{mild_valid} of {mild}");
}
