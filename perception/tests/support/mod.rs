//! Rendered noisy Kinect1 frames of the seeded oil-change scene, for registration tests.
#![allow(dead_code)]

use nalgebra::Isometry3;
use perception::cloud::{DepthParams, DepthProjector, PointCloud};
use robots::models::system;
use robots::sensor::{Frame, FrameTruth, JointState};
use robots::{Kinect1Rig, SystemModel};
use scenes::{ObjectKind, Scene};
use sim::kinect::{Kinect1Sim, NoiseParams};
use sim::render::RenderScene;

/// An arm pose reaching over the table (as `dsr render`'s default), so the robot partly occludes too.
const ARM_Q: [f64; 7] = [0.0, 0.8, 0.0, -1.2, 0.0, 1.0, 0.0];

/// `count` frames of scene seed `seed`: head poses taken every `stride` poses along the scene's head
/// trajectory, starting at `first`. The true device is the nominal rig perturbed by `seed`, with the default
/// (noisy) Kinect model.
pub fn render(seed: u64, first: usize, stride: usize, count: usize) -> Vec<(Frame, FrameTruth)> {
    let scene = Scene::resolve("oil_change").expect("builtin scene");
    let mut inst = scene.instantiate(seed).expect("instantiate");
    if seed >= 100 {
        shuffle_task_objects(&mut inst, seed);
    }
    let sys = system();
    let kinect = Kinect1Sim::new(Kinect1Rig::nominal().perturbed(seed), NoiseParams::default(), seed);
    let head = inst.camera_trajectory.head_poses();
    let mut head = if head.is_empty() { vec![(inst.robot.head_pan, inst.robot.head_tilt)] } else { head };
    if seed >= 100 {
        head = aimed_head_poses(&inst, seed, first + stride * count + 1);
    }
    let arm = inst.robot.arm_q.unwrap_or(ARM_Q);
    let q0 = SystemModel::compose_q([head[0].0, head[0].1], &arm, 0.05);
    let mut rs = RenderScene::from_instance(&inst, &sys, &q0);
    (0..count)
        .map(|k| {
            let i = first + k * stride;
            let (pan, tilt) = head[i % head.len()];
            let q = SystemModel::compose_q([pan, tilt], &arm, 0.05);
            rs.set_robot(&sys, &inst.robot.t_world_base, &q);
            let t_world_ir = inst.robot.t_world_base * sys.tree.link_pose(&q, sys.links.kinect_ir);
            kinect.capture(&rs, &t_world_ir, i as u64, i as f64 / 30.0, JointState::default())
        })
        .collect()
}

/// Moves the engine (with whatever sits within 0.2 m of it, e.g. the cap in its port), the funnel and the oil
/// bottle to seeded random places and headings on the table (x 0.45..1.05 m, y -0.45..0.45 m), keeping
/// their footprints apart from each other and from the clutter, so seeds give different layouts.
pub fn shuffle_task_objects(inst: &mut scenes::SceneInstance, seed: u64) {
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let radius_xy =
        |o: &scenes::PlacedObject| o.mesh.vertices.iter().map(|v| v.x.hypot(v.y)).fold(0.0, f64::max);
    let movers: Vec<usize> = inst
        .objects
        .iter()
        .enumerate()
        .filter(|(_, o)| matches!(o.kind, ObjectKind::Engine | ObjectKind::Funnel | ObjectKind::OilBottle))
        .map(|(i, _)| i)
        .collect();
    let engine_at = inst.objects.iter().find(|o| o.kind == ObjectKind::Engine).map(|o| o.t_world_object);
    let riders: Vec<usize> = match engine_at {
        Some(t) => inst
            .objects
            .iter()
            .enumerate()
            .filter(|(_, o)| {
                o.kind == ObjectKind::Cap
                    && (o.t_world_object.translation.vector - t.translation.vector).xy().norm() < 0.2
            })
            .map(|(i, _)| i)
            .collect(),
        None => vec![],
    };
    let mut placed: Vec<(f64, f64, f64)> = inst
        .objects
        .iter()
        .enumerate()
        .filter(|(i, o)| {
            !movers.contains(i) && !riders.contains(i) && o.kind != ObjectKind::Table && !o.is_static
        })
        .map(|(_, o)| (o.t_world_object.translation.x, o.t_world_object.translation.y, radius_xy(o)))
        .collect();
    for &i in &movers {
        let r = radius_xy(&inst.objects[i]);
        for _ in 0..200 {
            let (x, y) = (rng.random_range(0.45..1.05), rng.random_range(-0.45..0.45));
            if placed.iter().all(|&(px, py, pr)| (x - px).hypot(y - py) > r + pr + 0.02) {
                let old = inst.objects[i].t_world_object;
                let yaw = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
                let new = Isometry3::from_parts(
                    Translation3::new(x, y, old.translation.z),
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
                );
                let delta = new * old.inverse();
                inst.objects[i].t_world_object = new;
                if inst.objects[i].kind == ObjectKind::Engine {
                    for &k in &riders {
                        inst.objects[k].t_world_object = delta * inst.objects[k].t_world_object;
                    }
                }
                placed.push((x, y, r));
                break;
            }
        }
    }
}

/// Head (pan, tilt) poses looking at the middle of the task objects, jittered by ±0.1 rad pan and ±0.06 rad
/// tilt (seeded). The pan axis is at (0, 0.10, 1.35) m in the torso frame; negative tilt looks down.
pub fn aimed_head_poses(inst: &scenes::SceneInstance, seed: u64, n: usize) -> Vec<(f64, f64)> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xa1);
    let task: Vec<_> = inst
        .objects
        .iter()
        .filter(|o| matches!(o.kind, ObjectKind::Engine | ObjectKind::Funnel | ObjectKind::OilBottle))
        .map(|o| inst.robot.t_world_base.inverse() * o.t_world_object * nalgebra::Point3::new(0.0, 0.0, 0.08))
        .collect();
    let c = task.iter().fold(nalgebra::Vector3::zeros(), |a, p| a + p.coords) / task.len().max(1) as f64;
    let pan = (c.y - 0.10).atan2(c.x);
    let tilt = -(1.40 - c.z).atan2((c.x * c.x + (c.y - 0.10).powi(2)).sqrt());
    (0..n)
        .map(|_| {
            (pan + rng.random_range(-0.1..0.1), (tilt + rng.random_range(-0.06..0.06)).clamp(-0.82, 0.52))
        })
        .collect()
}

/// True when the bounding sphere of `mesh` at `t_rgb_object` projects entirely inside the RGB image (the
/// object is in the field of view; clutter may still occlude it).
pub fn fully_in_view(
    truth: &FrameTruth,
    mesh: &perception::candidates::PreparedMesh,
    t_rgb_object: &Isometry3<f64>,
) -> bool {
    let c = t_rgb_object * mesh.centre();
    let k = truth.rig.rgb.intrinsics;
    if c.z <= mesh.radius() {
        return false;
    }
    let (u, v) = (k.fx * c.x / c.z + k.cx, k.fy * c.y / c.z + k.cy);
    let (ru, rv) = (k.fx * mesh.radius() / c.z, k.fy * mesh.radius() / c.z);
    u - ru >= 0.0 && v - rv >= 0.0 && u + ru <= k.width as f64 - 1.0 && v + rv <= k.height as f64 - 1.0
}

/// The crop of `kind` with ORACLE segmentation (the frame's true label image) and ORACLE calibration (the
/// frame's true rig), in the RGB camera frame, and the object's true `T_rgb_object`.
pub fn oracle_crop(
    frame: &Frame,
    truth: &FrameTruth,
    kind: &ObjectKind,
) -> (PointCloud, Option<Isometry3<f64>>) {
    let projector = DepthProjector::from_rig(&truth.rig);
    let crop = projector
        .crop_from_depth_mm(&frame.depth_mm, &truth.labels_rgb, kind.class().id(), &DepthParams::default())
        .expect("valid frame");
    let t = truth
        .objects
        .iter()
        .find(|o| o.class_id == kind.class().id())
        .map(|o| truth.t_world_rgb.inverse() * o.t_world_object);
    (crop, t)
}

/// Median of a list (upper median for even lengths).
pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}
