//! The default scene with the robot, rendered through the Kinect simulator from the head camera.

use robots::models::system;
use robots::sensor::JointState;
use robots::{Kinect1Rig, SystemModel};
use scenes::{ObjectClass, Scene};
use sim::kinect::{Kinect1Sim, NoiseParams};
use sim::render::{RenderScene, RobotGeometry};

#[test]
fn default_scene_shows_objects_and_the_arm() {
    let inst = Scene::resolve("oil_change").unwrap().instantiate(1).unwrap();
    let sys = system();
    // An arm pose reaching over the table, inside the head camera's view.
    let arm = [0.0, 0.8, 0.0, -1.2, 0.0, 1.0, 0.0];
    let q = SystemModel::compose_q([inst.robot.head_pan, inst.robot.head_tilt], &arm, 0.05);
    let scene = RenderScene::from_instance(&inst, &sys, &q);
    let robot_parts = RobotGeometry::cached(&sys.tree).parts.len();
    assert!(robot_parts > 5);
    assert_eq!(scene.items.iter().filter(|i| i.is_robot).count(), robot_parts);
    let t_world_ir = inst.robot.t_world_base * sys.tree.link_pose(&q, sys.links.kinect_ir);
    let kinect = Kinect1Sim::new(Kinect1Rig::nominal(), NoiseParams::default(), 1);
    let (frame, truth) = kinect.capture(&scene, &t_world_ir, 0, 0.0, JointState::default());
    let mut count = [0usize; 6];
    for p in truth.labels_rgb.pixels() {
        count[p[0] as usize] += 1;
    }
    for class in [ObjectClass::Engine, ObjectClass::Robot, ObjectClass::Background] {
        assert!(count[class.id() as usize] > 2000, "{class:?}: {count:?}");
    }
    // Most pixels that see a surface within range keep a depth (the rest: shadows, edges, grazing).
    let ideal = Kinect1Sim::new(Kinect1Rig::nominal(), NoiseParams::ideal(), 1);
    let (ideal_frame, _) = ideal.capture(&scene, &t_world_ir, 0, 0.0, JointState::default());
    let in_range = ideal_frame.depth_mm.pixels().filter(|p| p[0] > 0).count();
    let valid = frame.depth_mm.pixels().filter(|p| p[0] > 0).count();
    assert!(in_range > 100_000, "{in_range}");
    assert!(valid as f64 > 0.8 * in_range as f64 && valid < in_range, "valid depth {valid} of {in_range}");
    // Instance ids in the image belong to scene objects or to robot parts.
    for p in truth.instances_rgb.pixels() {
        assert!(p[0] == 0 || scene.items.iter().any(|i| i.instance_id == p[0]));
    }
    // Moving the robot updates only its parts.
    let mut moved = scene.clone();
    let q2 = SystemModel::compose_q([0.3, -0.5], &arm, 0.0);
    moved.set_robot(&sys, &inst.robot.t_world_base, &q2);
    assert_eq!(moved.items.len(), scene.items.len());
    assert!(moved
        .items
        .iter()
        .zip(&scene.items)
        .any(|(a, b)| a.is_robot && a.t_world_item != b.t_world_item));
}
