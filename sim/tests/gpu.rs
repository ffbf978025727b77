//! GPU renderer vs CPU renderer (feature `gpu`): the default scene through both, compared pixel by pixel.
//! Skipped, with a message, only where the machine has no GPU adapter at all (`.ci/run` installs lavapipe).

use std::sync::Arc;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robots::models::system;
use robots::sensor::JointState;
use robots::{CameraModel, Intrinsics, Kinect1Rig, SystemModel};
use scenes::{ObjectClass, Scene};
use sim::gpu::{GpuError, GpuRenderer};
use sim::kinect::{Kinect1Sim, NoiseParams};
use sim::render::{render_view, RenderOptions, RenderScene, ViewBuffers};

/// The GPU renderer, or `None` (with a message) where no adapter exists. Any other failure fails the test.
fn gpu() -> Option<GpuRenderer> {
    match GpuRenderer::new() {
        Ok(r) => {
            eprintln!("gpu adapter: {}", r.adapter_summary());
            Some(r)
        }
        Err(e @ GpuError::NoAdapter { .. }) => {
            eprintln!("SKIPPED: {e}");
            None
        }
        Err(e) => panic!("{e}"),
    }
}

/// The default scene (oil_change, seed 1) with the arm in view, and the head camera pose.
fn default_scene() -> (RenderScene, Isometry3<f64>) {
    let inst = Scene::resolve("oil_change").unwrap().instantiate(1).unwrap();
    let sys = system();
    let arm = [0.0, 0.8, 0.0, -1.2, 0.0, 1.0, 0.0];
    let q = SystemModel::compose_q([inst.robot.head_pan, inst.robot.head_tilt], &arm, 0.05);
    let scene = RenderScene::from_instance(&inst, &sys, &q);
    let t_world_ir = inst.robot.t_world_base * sys.tree.link_pose(&q, sys.links.kinect_ir);
    (scene, t_world_ir)
}

/// Silhouette band of a CPU render: pixels with a neighbour within 2 pixels (5x5) that shows another item,
/// or the same item across a depth jump of more than 1 % (an occluding edge of one object over itself).
fn edge_band(v: &ViewBuffers) -> Vec<bool> {
    let (w, h) = (v.width as i64, v.height as i64);
    (0..w * h)
        .map(|i| {
            let (u, r) = (i % w, i / w);
            let (me, z) = (v.item[i as usize], v.depth_m[i as usize]);
            (-2..=2).any(|dv| {
                (-2..=2).any(|du| {
                    let (a, b) = (u + du, r + dv);
                    let j = (b * w + a) as usize;
                    a >= 0
                        && b >= 0
                        && a < w
                        && b < h
                        && (v.item[j] != me || (v.depth_m[j] - z).abs() > 0.01 * z)
                })
            })
        })
        .collect()
}

/// Comparison of one GPU view against the CPU view of the same camera.
#[derive(Debug)]
#[allow(dead_code)] // fields are read through Debug in the test output
struct Diff {
    pixels: usize,
    band: usize,
    label_mismatch: usize,
    label_mismatch_outside_band: usize,
    max_depth_diff_m: f64,
    max_depth_diff_outside_band_m: f64,
    /// Pixels off the band, same item, depth off by more than 0.5 mm.
    depth_outliers_outside_band: usize,
    max_rgb_diff_outside_band: f32,
}

impl Diff {
    /// The criteria: labels identical off the silhouette band (up to 1 in 50,000 pixels, room for
    /// a rasteriser that rounds a sub-pixel sliver differently), and depth within 0.5 mm everywhere off the
    /// band where both see the same item.
    fn within_tolerance(&self) -> bool {
        self.label_mismatch_outside_band * 50_000 <= self.pixels
            && self.max_depth_diff_outside_band_m <= 0.5e-3
    }
}

#[allow(clippy::needless_range_loop)] // indexes five parallel per-pixel arrays
fn compare(cpu: &ViewBuffers, gpu: &ViewBuffers) -> Diff {
    assert_eq!((cpu.width, cpu.height), (gpu.width, gpu.height));
    let band = edge_band(cpu);
    let mut d = Diff {
        pixels: cpu.item.len(),
        band: band.iter().filter(|&&b| b).count(),
        label_mismatch: 0,
        label_mismatch_outside_band: 0,
        max_depth_diff_m: 0.0,
        max_depth_diff_outside_band_m: 0.0,
        depth_outliers_outside_band: 0,
        max_rgb_diff_outside_band: 0.0,
    };
    for i in 0..cpu.item.len() {
        let same = cpu.class_id[i] == gpu.class_id[i]
            && cpu.instance_id[i] == gpu.instance_id[i]
            && cpu.item[i] == gpu.item[i];
        if !same {
            d.label_mismatch += 1;
            if !band[i] {
                d.label_mismatch_outside_band += 1;
            }
            continue;
        }
        let dz = (cpu.depth_m[i] as f64 - gpu.depth_m[i] as f64).abs();
        d.max_depth_diff_m = d.max_depth_diff_m.max(dz);
        if !band[i] {
            d.max_depth_diff_outside_band_m = d.max_depth_diff_outside_band_m.max(dz);
            d.depth_outliers_outside_band += (dz > 0.5e-3) as usize;
            if !cpu.rgb.is_empty() {
                for ch in 0..3 {
                    d.max_rgb_diff_outside_band =
                        d.max_rgb_diff_outside_band.max((cpu.rgb[i][ch] - gpu.rgb[i][ch]).abs());
                }
            }
        }
    }
    d
}

#[test]
fn views_of_the_default_scene_match_the_cpu_renderer() {
    let Some(mut gpu) = gpu() else { return };
    let (scene, t_world_ir) = default_scene();
    // The perturbed rig: both cameras have Brown-Conrady distortion.
    let rig = Kinect1Rig::nominal().perturbed(3);
    assert!(!rig.ir.distortion.is_zero() && !rig.rgb.distortion.is_zero());
    let ir_opts = RenderOptions { shading: false, ..Default::default() };
    let rgb_opts = RenderOptions { normals: false, ..Default::default() };
    let t_world_rgb = t_world_ir * rig.t_ir_rgb;
    for (name, camera, pose, opts) in [
        ("ir", rig.ir, t_world_ir, ir_opts),
        ("rgb", rig.rgb, t_world_rgb, rgb_opts),
        ("ir pinhole", CameraModel::pinhole(rig.ir.intrinsics), t_world_ir, ir_opts),
    ] {
        let cpu = render_view(&scene, &camera, &pose, &opts);
        let g = gpu.render_view(&scene, &camera, &pose, &opts).unwrap();
        let d = compare(&cpu, &g);
        eprintln!("{name}: {d:?}");
        assert!(cpu.num_hits() > 100_000, "{name}: the camera sees the scene");
        // Labels identical except on the silhouette band, depth within 0.5 mm off the band wherever both
        // see the same item (f32 ray-plane depth on the GPU against f64 on the CPU).
        assert!(d.within_tolerance(), "{name}: {d:?}");
        assert_eq!(d.depth_outliers_outside_band, 0, "{name}: {d:?}");
        assert!(d.label_mismatch * 500 < d.pixels, "{name}: {d:?}");
        // Shading within about one 8-bit level: on a shared edge the two renderers may pick neighbouring
        // triangles of one surface (same depth, slightly different flat normals).
        assert!(d.max_rgb_diff_outside_band < 5e-3, "{name}: {d:?}");
        if opts.normals {
            // Normals agree where both picked the same item away from edges (shared-edge ties may pick the
            // neighbouring triangle, so compare loosely).
            let band = edge_band(&cpu);
            let agree = (0..cpu.item.len())
                .filter(|&i| !band[i] && cpu.item[i] == g.item[i] && cpu.depth_m[i] > 0.0)
                .filter(|&i| {
                    let (a, b) = (cpu.normal_camera[i], g.normal_camera[i]);
                    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] > 0.9999
                })
                .count();
            let hits = (0..cpu.item.len()).filter(|&i| !band[i] && cpu.depth_m[i] > 0.0).count();
            assert!(agree as f64 > 0.995 * hits as f64, "{name}: normals agree on {agree} of {hits}");
        }
    }
    // Determinism: the same view twice is bit-identical.
    let a = gpu.render_view(&scene, &rig.ir, &t_world_ir, &ir_opts).unwrap();
    let b = gpu.render_view(&scene, &rig.ir, &t_world_ir, &ir_opts).unwrap();
    assert_eq!(a, b);
}

#[test]
fn kinect_captures_match_the_cpu_path() {
    let Some(mut gpu) = gpu() else { return };
    let (scene, t_world_ir) = default_scene();
    let rig = Kinect1Rig::nominal().perturbed(5);
    // Noise-free: depth in mm and both label images agree except on the silhouette band.
    let ideal = Kinect1Sim::new(rig, NoiseParams::ideal(), 5);
    let (cf, ct, cv) = ideal.capture_with_views(&scene, &t_world_ir, 0, 0.0, JointState::default());
    let (gf, gt) = gpu.capture(&ideal, &scene, &t_world_ir, 0, 0.0, JointState::default()).unwrap();
    let band = edge_band(&cv.ir);
    let mut depth_off = 0;
    for (i, (a, b)) in cf.depth_mm.pixels().zip(gf.depth_mm.pixels()).enumerate() {
        if !band[i] && (a[0] as i32 - b[0] as i32).abs() > (a[0] != b[0]) as i32 {
            depth_off += 1;
        }
    }
    assert!(
        depth_off * 50_000 <= cf.depth_mm.len(),
        "noise-free depth off by more than the mm rounding at {depth_off} px off the silhouette band"
    );
    let band_rgb = edge_band(&cv.rgb);
    let label_off_band = (0..band.len())
        .filter(|&i| {
            let (u, v) = ((i % cv.ir.width as usize) as u32, (i / cv.ir.width as usize) as u32);
            !band[i] && ct.labels_ir.get_pixel(u, v) != gt.labels_ir.get_pixel(u, v)
        })
        .count()
        + (0..band_rgb.len())
            .filter(|&i| {
                let (u, v) = ((i % cv.rgb.width as usize) as u32, (i / cv.rgb.width as usize) as u32);
                !band_rgb[i] && ct.labels_rgb.get_pixel(u, v) != gt.labels_rgb.get_pixel(u, v)
            })
            .count();
    eprintln!(
        "ideal capture: {depth_off} depth px (> 1 mm) and {label_off_band} label px differ off the band"
    );
    assert!(label_off_band * 50_000 <= 2 * band.len(), "{label_off_band} label px differ off the band");
    let label_diff = ct.labels_ir.pixels().zip(gt.labels_ir.pixels()).filter(|(a, b)| a != b).count();
    assert!(label_diff * 500 < ct.labels_ir.len(), "{label_diff}");
    let rgb_diff = cf.rgb.pixels().zip(gf.rgb.pixels()).filter(|(a, b)| a != b).count();
    eprintln!("ideal capture: {label_diff} IR label px and {rgb_diff} RGB px differ");
    assert!(rgb_diff * 100 < cf.rgb.len() / 3, "{rgb_diff}");
    // With noise (same seed): the same noise model on nearly the same renders; sub-micrometre depth
    // differences still flip a few disparity quantisation steps and shifted-depth lookups.
    let noisy = Kinect1Sim::new(rig, NoiseParams::default(), 5);
    let (cf, _) = noisy.capture(&scene, &t_world_ir, 3, 0.1, JointState::default());
    let (gf, _) = gpu.capture(&noisy, &scene, &t_world_ir, 3, 0.1, JointState::default()).unwrap();
    let same = cf.depth_mm.pixels().zip(gf.depth_mm.pixels()).filter(|(a, b)| a == b).count();
    let valid_c = cf.depth_mm.pixels().filter(|p| p[0] > 0).count();
    let valid_g = gf.depth_mm.pixels().filter(|p| p[0] > 0).count();
    eprintln!(
        "noisy capture: {same} of {} depth px identical; valid {valid_c} cpu, {valid_g} gpu",
        cf.depth_mm.len()
    );
    assert!(same as f64 > 0.95 * cf.depth_mm.len() as f64);
    assert!((valid_c as f64 - valid_g as f64).abs() < 0.005 * valid_c as f64);
}

#[test]
fn model_candidate_batch_matches_single_cpu_renders() {
    let Some(mut gpu) = gpu() else { return };
    let inst = Scene::resolve("oil_change").unwrap().instantiate(1).unwrap();
    let engine = inst.objects.iter().find(|o| o.class == ObjectClass::Engine).unwrap();
    let mesh: Arc<scenes::TriMesh> = engine.mesh.clone();
    let camera = CameraModel::pinhole(Intrinsics {
        width: 250,
        height: 250,
        fx: 300.0,
        fy: 300.0,
        cx: 124.5,
        cy: 124.5,
    });
    // Views on a sphere around the object, looking at its centre.
    let (lo, hi) = mesh.aabb().unwrap();
    let centre = nalgebra::center(&lo, &hi);
    // 96 views of 250x250: more than one submission's worth (the renderer splits at ~4 M pixels).
    let n_views = 96;
    let poses: Vec<Isometry3<f64>> = (0..n_views)
        .map(|i| {
            let az = i as f64 * std::f64::consts::TAU / n_views as f64;
            let el = 0.3 + 0.4 * ((i % 3) as f64);
            let eye = centre.coords + 0.9 * Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            let z = (centre.coords - eye).normalize();
            let x = z.cross(&Vector3::z()).normalize();
            let y = z.cross(&x);
            let r = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z]);
            let t_object_camera =
                Isometry3::from_parts(Translation3::from(eye), UnitQuaternion::from_rotation_matrix(&r));
            t_object_camera.inverse()
        })
        .collect();
    let views = gpu.render_mesh_views(&mesh, ObjectClass::Engine.id(), &camera, &poses).unwrap();
    assert_eq!(views.len(), poses.len());
    let scene = RenderScene {
        items: vec![sim::render::RenderItem {
            name: "model".into(),
            mesh: mesh.clone(),
            t_world_item: Isometry3::identity(),
            class_id: ObjectClass::Engine.id(),
            instance_id: 1,
            color: [1.0; 3],
            texture: None,
            is_robot: false,
            // As the CPU candidate renders do (the engine mesh is closed); the GPU draws both faces.
            backface_culling: sim::render::is_closed(&mesh),
        }],
        ..Default::default()
    };
    let (mut worst_mismatch, mut worst_dz) = (0usize, 0.0f64);
    for (t, g) in poses.iter().zip(&views) {
        let cpu = render_view(&scene, &camera, &t.inverse(), &RenderOptions::depth_only());
        assert!(cpu.num_hits() > 2000);
        let d = compare(&cpu, g);
        assert!(d.within_tolerance(), "{d:?}");
        assert_eq!(d.label_mismatch_outside_band, 0, "{d:?}");
        worst_mismatch = worst_mismatch.max(d.label_mismatch);
        worst_dz = worst_dz.max(d.max_depth_diff_outside_band_m);
    }
    eprintln!(
        "candidate batch: worst view {worst_mismatch} label px differ, max depth diff {worst_dz:.2e} m"
    );
}
