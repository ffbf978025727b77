//! One dataset sample: draw a scene, dress it, pose the robot, capture the Kinect RGB image, reduce it.

use image::{GrayImage, RgbImage};
use nalgebra::Isometry3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robots::sensor::{Frame, FrameTruth, JointState};
use robots::{Kinect1Rig, SystemModel};
use scenes::SceneError;

use super::appearance::{random_lighting, scene_items};
use super::downsample::{box_mean_rgb, majority_labels, DownsampleError};
use super::layout::{random_scene, SceneFamily};
use crate::kinect::{Kinect1Sim, NoiseParams};
use crate::render::{RenderScene, RobotGeometry};

/// What to render for one sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleSpec {
    /// Sample number (also the Kinect noise frame index).
    pub index: u64,
    /// Seed of every random choice of this sample.
    pub seed: u64,
    /// Layout family.
    pub family: SceneFamily,
    /// Output width, pixels (640 divided by an integer).
    pub width: u32,
    /// Output height, pixels (480 divided by the same integer).
    pub height: u32,
}

/// A rendered sample.
#[derive(Clone, Debug)]
pub struct Sample {
    /// RGB image at the output size (8-bit sRGB, the Kinect's noise included).
    pub rgb: RgbImage,
    /// Class id per pixel at the output size (`scenes::ObjectClass` ids).
    pub labels: GrayImage,
    /// The full 640x480 Kinect frame (RGB, depth, joints).
    pub frame: Frame,
    /// Its ground truth at full resolution.
    pub truth: FrameTruth,
}

/// Height of the table top above the floor (m), for keeping the arm above it.
const TABLE_TOP_Z: f64 = 0.72;

/// A random arm pose that keeps every arm and gripper link origin at least 8 cm above the table top where
/// it is over the table (up to 40 draws, else a tucked pose), and a random gripper opening (m).
fn random_arm(system: &SystemModel, head: [f64; 2], rng: &mut impl Rng) -> ([f64; 7], f64) {
    let opening = rng.random_range(0.0..0.085);
    for _ in 0..40 {
        let arm = [
            rng.random_range(-1.2..1.2),
            rng.random_range(-0.3..1.3),
            rng.random_range(-0.8..0.8),
            rng.random_range(-2.0..-0.4),
            rng.random_range(-1.5..1.5),
            rng.random_range(-1.2..1.8),
            rng.random_range(-3.0..3.0),
        ];
        let q = SystemModel::compose_q(head, &arm, opening);
        let poses = system.tree.link_poses(&q);
        let arm_base = system.links.arm_base.0;
        let clear = poses.iter().enumerate().skip(arm_base).all(|(_, t)| {
            let p = t.translation.vector;
            let over_table = (0.30..1.20).contains(&p.x) && (-0.65..0.65).contains(&p.y);
            !over_table || p.z > TABLE_TOP_Z + 0.08
        });
        if clear {
            return (arm, opening);
        }
    }
    ([0.0, -0.6, 0.0, -1.9, 0.0, 1.0, 0.0], opening)
}

/// Head pan and tilt (rad) that aim the Kinect roughly at `target` (world, m) from the pan axis at
/// (0, 0.10, 1.35) on the torso, with a little noise, within the PTU-E46 limits.
fn aim_head(target: [f64; 3], rng: &mut impl Rng) -> [f64; 2] {
    let (dx, dy, dz) = (target[0], target[1] - 0.10, 1.40 - target[2]);
    let pan = dy.atan2(dx) + rng.random_range(-0.08..0.08);
    let tilt = -dz.atan2((dx * dx + dy * dy).sqrt()) + rng.random_range(-0.08..0.08);
    [pan.clamp(-2.7, 2.7), tilt.clamp(-0.82, 0.5)]
}

/// Renders one sample.
///
/// # Errors
/// [`SceneError`] if no scene could be placed in 10 draws, [`DownsampleError`] for a bad output size (both
/// wrapped in [`SampleError`]).
pub fn render_sample(
    spec: &SampleSpec,
    system: &SystemModel,
    robot: &RobotGeometry,
) -> Result<Sample, SampleError> {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut last_err = None;
    let mut inst = None;
    for _ in 0..10 {
        match random_scene(spec.family, &mut rng).and_then(|s| s.instantiate(rng.random())) {
            Ok(i) => {
                inst = Some(i);
                break;
            }
            Err(e) => last_err = Some(e),
        }
    }
    let inst = match (inst, last_err) {
        (Some(i), _) => i,
        (None, Some(e)) => return Err(SampleError::Scene(e)),
        (None, None) => unreachable!("the loop runs at least once"),
    };
    let mut scene = RenderScene { items: scene_items(&inst, &mut rng), ..Default::default() };
    random_lighting(&mut scene, &mut rng);
    let engine_xy = inst
        .object("engine")
        .map(|o| [o.t_world_object.translation.x, o.t_world_object.translation.y])
        .unwrap_or([0.7, 0.0]);
    let target = [
        engine_xy[0] + rng.random_range(-0.2..0.2),
        engine_xy[1] + rng.random_range(-0.25..0.25),
        TABLE_TOP_Z + 0.05,
    ];
    let head = aim_head(target, &mut rng);
    let (arm, opening) = random_arm(system, head, &mut rng);
    let q = SystemModel::compose_q(head, &arm, opening);
    let t_world_base: Isometry3<f64> = inst.robot.t_world_base;
    let t_world_links: Vec<Isometry3<f64>> =
        system.tree.link_poses(&q).into_iter().map(|t| t_world_base * t).collect();
    let first_id = scene.items.iter().map(|i| i.instance_id).max().unwrap_or(0) + 1;
    scene.items.extend(robot.items(&t_world_links, first_id));
    let rig = Kinect1Rig::nominal().perturbed(rng.random());
    let sim = Kinect1Sim::new(rig, NoiseParams::default(), rng.random());
    let t_world_ir = t_world_links[system.links.kinect_ir.0];
    let joints = JointState {
        names: system.tree.joint_names().into_iter().map(String::from).collect(),
        positions: q.clone(),
    };
    let (frame, truth) = sim.capture(&scene, &t_world_ir, spec.index, 0.0, joints);
    let rgb = box_mean_rgb(&frame.rgb, spec.width, spec.height)?;
    let labels = majority_labels(&truth.labels_rgb, spec.width, spec.height)?;
    Ok(Sample { rgb, labels, frame, truth })
}

/// Why a sample could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    /// No valid scene could be drawn.
    #[error("drawing a dataset scene: {0}")]
    Scene(#[from] SceneError),
    /// The output size is not an integer reduction of 640x480.
    #[error(transparent)]
    Size(#[from] DownsampleError),
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(seed: u64, family: SceneFamily) -> SampleSpec {
        SampleSpec { index: 0, seed, family, width: 320, height: 240 }
    }

    #[test]
    fn samples_are_deterministic_labelled_and_reduced() {
        let system = robots::models::system();
        let robot = RobotGeometry::new(&system.tree);
        let a = render_sample(&spec(11, SceneFamily::HeldOut), &system, &robot).unwrap();
        let b = render_sample(&spec(11, SceneFamily::HeldOut), &system, &robot).unwrap();
        assert_eq!(a.rgb, b.rgb);
        assert_eq!(a.labels, b.labels);
        assert_eq!((a.rgb.dimensions(), a.labels.dimensions()), ((320, 240), (320, 240)));
        assert_eq!(a.frame.rgb.dimensions(), (640, 480));
        let c = render_sample(&spec(12, SceneFamily::HeldOut), &system, &robot).unwrap();
        assert_ne!(a.rgb, c.rgb);
        // The head aims at the engine: it is in view. Clutter (and table, floor, wall) pixels are background.
        let engine = a.labels.as_raw().iter().filter(|&&l| l == scenes::ObjectClass::Engine.id()).count();
        assert!(engine > 500, "engine covers {engine} px");
        let task: Vec<u16> = a
            .truth
            .objects
            .iter()
            .filter(|o| o.class_id != scenes::ObjectClass::Background.id())
            .map(|o| o.instance_id)
            .collect();
        for (inst, label) in a.truth.instances_rgb.as_raw().iter().zip(a.truth.labels_rgb.as_raw()) {
            let is_object = a.truth.objects.iter().any(|o| o.instance_id == *inst);
            if is_object && !task.contains(inst) {
                assert_eq!(*label, 0, "clutter or furniture pixel labelled {label}");
            }
        }
    }
}
