//! Kinematic checks of the task planners (oracle mode: the true engine pose). The physics trials (20/20 cap
//! grasps, 50/50 insertions executed in simulation) run through [`super::PlanExecutor`] elsewhere.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenes::objects::cap::cap_mesh;
use scenes::objects::{t_engine_cap_seated, t_funnel_tip};
use scenes::{ObjectClass, SceneInstance};

use super::*;
use crate::arm::Arm;
use crate::collision::{hull_shape, world_from_scene, CollisionWorld, ObstacleModel};
use crate::validate::{ValidationConfig, Validator};

fn scene() -> SceneInstance {
    scenes::builtin("oil_change").unwrap().instantiate(1).unwrap()
}

fn arm_for(scene: &SceneInstance) -> Arm {
    let r = &scene.robot;
    Arm::iiwa(r.t_world_base, [r.head_pan, r.head_tilt], robots::models::GRIPPER_MAX_OPENING_M).unwrap()
}

fn q_start(scene: &SceneInstance) -> Vec<f64> {
    scene.robot.arm_q.map(|q| q.to_vec()).unwrap_or_else(|| crate::arm::Q_READY.to_vec())
}

/// Only the table, the engine and the cap, the engine moved to `t_world_engine` (cap seated in it).
fn moved_engine_scene(base: &SceneInstance, t_world_engine: &Isometry3<f64>) -> SceneInstance {
    let mut s = base.clone();
    s.objects.retain(|o| matches!(o.class, ObjectClass::Engine | ObjectClass::Cap) || o.name == "table");
    for o in &mut s.objects {
        match o.class {
            ObjectClass::Engine => o.t_world_object = *t_world_engine,
            ObjectClass::Cap => o.t_world_object = t_world_engine * t_engine_cap_seated(),
            _ => {}
        }
    }
    s
}

fn random_engine_pose(base: &SceneInstance, rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    let e = base.first_of_class(ObjectClass::Engine).unwrap().t_world_object;
    Isometry3::from_parts(
        Translation3::new(rng.random_range(0.60..0.80), rng.random_range(-0.15..0.15), e.translation.z),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-0.6..0.6)),
    )
}

fn engine_pose(s: &SceneInstance) -> Isometry3<f64> {
    s.first_of_class(ObjectClass::Engine).unwrap().t_world_object
}

fn grasp_checks(arm: &Arm, s: &SceneInstance, g: &CapGraspPlan) {
    let p = &g.plan;
    // The TCP reaches the cap grasp point within 0.5 mm at the end of the descent.
    let q = p.positions_at_end_of("descend").unwrap();
    let tcp = arm.world_tcp(&q);
    let err = (tcp.translation.vector - g.t_world_tcp_grasp.translation.vector).norm();
    assert!(err < 5e-4, "grasp position error {err}");
    assert!(tcp.rotation.angle_to(&g.t_world_tcp_grasp.rotation) < 0.5f64.to_radians());
    // Grasp point is the cap's (from the engine model) grip middle, on the cap axis.
    let cap = s.first_of_class(ObjectClass::Cap).unwrap().t_world_object;
    let local = cap.inverse() * nalgebra::Point3::from(tcp.translation.vector);
    assert!(
        (local.x * local.x + local.y * local.y).sqrt() < 5e-4 && (local.z - 0.010).abs() < 5e-4,
        "{local}"
    );
    // Lift: 50 mm straight up the cap axis.
    let q = p.positions_at_end_of("lift").unwrap();
    let lifted = arm.world_tcp(&q).translation.vector - tcp.translation.vector;
    let axis = cap.rotation * Vector3::z();
    assert!((lifted - 0.05 * axis).norm() < 5e-4, "lift {lifted}");
    // Gripper: open at the start, close when the descent ends.
    assert_eq!(p.gripper_events.len(), 2);
    assert_eq!(p.gripper_events[0].command, GripperCommand::Open);
    assert_eq!(p.gripper_events[1].command, GripperCommand::Close);
    assert!((p.gripper_events[1].time_s - p.segment("descend").unwrap().t_end).abs() < 1e-9);
    // The validator (static scene, cap seated) finds nothing: limits, collisions with table/engine/cap, ...
    let mut v = Validator::new(
        arm.clone(),
        world_from_scene(arm.collision.clone(), arm.t_world_base, s, ObstacleModel::ExactEngine, &[])
            .unwrap(),
        ValidationConfig::for_arm(arm),
    );
    let report = v.validate(&p.trajectory);
    assert!(report.passed(), "{report}");
}

#[test]
fn cap_grasp_in_the_oil_change_scene() {
    let s = scene();
    let arm = arm_for(&s);
    let world =
        world_from_scene(arm.collision.clone(), arm.t_world_base, &s, ObstacleModel::ExactEngine, &[])
            .unwrap();
    let settings = PlannerSettings::for_arm(&arm);
    let g = plan_cap_grasp(
        &arm,
        &world,
        "engine",
        "cap",
        &engine_pose(&s),
        &q_start(&s),
        &settings,
        &CapGraspParams::default(),
    )
    .unwrap();
    grasp_checks(&arm, &s, &g);
    let names: Vec<&str> = g.plan.segments.iter().map(|s| s.name.as_str()).collect();
    assert!(names.ends_with(&["approach", "descend", "close", "lift", "retreat"]), "{names:?}");
}

#[test]
fn cap_grasps_over_random_engine_placements() {
    let base = scene();
    let arm = arm_for(&base);
    let settings = PlannerSettings::for_arm(&arm);
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    for trial in 0..20 {
        let t_world_engine = random_engine_pose(&base, &mut rng);
        let s = moved_engine_scene(&base, &t_world_engine);
        let world =
            world_from_scene(arm.collision.clone(), arm.t_world_base, &s, ObstacleModel::ExactEngine, &[])
                .unwrap();
        let g = plan_cap_grasp(
            &arm,
            &world,
            "engine",
            "cap",
            &t_world_engine,
            &q_start(&s),
            &settings,
            &CapGraspParams::default(),
        )
        .unwrap_or_else(|e| panic!("trial {trial}: {e}"));
        grasp_checks(&arm, &s, &g);
    }
}

fn insertion_checks(arm: &Arm, s: &SceneInstance, ins: &InsertionPlan, params: &InsertionParams) {
    let q = ins.plan.positions_at_end_of("insert").unwrap();
    let tip = arm.world_tcp(&q) * params.t_tcp_funnel * t_funnel_tip();
    let local = ins.t_world_port.inverse() * nalgebra::Point3::from(tip.translation.vector);
    // 21 mm inside along the port axis, on the axis, pointing in.
    assert!((local.z + 0.021).abs() < 5e-4, "depth {}", -local.z);
    assert!((local.x * local.x + local.y * local.y).sqrt() < 5e-4, "radial {local}");
    let tip_z = tip.rotation * Vector3::z();
    let port_z = ins.t_world_port.rotation * Vector3::z();
    assert!(tip_z.angle(&-port_z) < 0.5f64.to_radians());
    // The validator: funnel held (its hull may touch only the engine), arm and gripper clear of everything.
    let mut world = world_from_scene(
        arm.collision.clone(),
        arm.t_world_base,
        s,
        ObstacleModel::ExactEngine,
        &["funnel", "cap"],
    )
    .unwrap();
    world.attach_to_tip(
        &arm.chain_tcp,
        "held:funnel",
        &params.t_tcp_funnel,
        hull_shape("f", &scenes::objects::funnel::funnel_mesh()).unwrap(),
    );
    world.allow_contact("held:funnel", "engine");
    let mut v = Validator::new(arm.clone(), world, ValidationConfig::for_arm(arm));
    let report = v.validate(&ins.plan.trajectory);
    assert!(report.passed(), "{report}");
}

#[test]
fn funnel_insertion_in_the_oil_change_scene() {
    let s = scene();
    let arm = arm_for(&s);
    let world = world_from_scene(
        arm.collision.clone(),
        arm.t_world_base,
        &s,
        ObstacleModel::ExactEngine,
        &["funnel", "cap"],
    )
    .unwrap();
    let settings = PlannerSettings::for_arm(&arm);
    let params = InsertionParams::default();
    let ins =
        plan_funnel_insertion(&arm, &world, "engine", &engine_pose(&s), &q_start(&s), &settings, &params)
            .unwrap();
    insertion_checks(&arm, &s, &ins, &params);
    let names: Vec<&str> = ins.plan.segments.iter().map(|s| s.name.as_str()).collect();
    assert!(names.ends_with(&["approach", "insert", "hold"]), "{names:?}");
    // The executor entry point replays the plan to the inserted pose.
    let out = KinematicExecutor { arm: &arm }.execute(&ins.plan).unwrap();
    assert_eq!(out.q_final, ins.q_inserted);
}

#[test]
fn funnel_insertions_over_random_engine_placements() {
    let base = scene();
    let arm = arm_for(&base);
    let settings = PlannerSettings::for_arm(&arm);
    let params = InsertionParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(50);
    let mut failures = Vec::new();
    for trial in 0..50 {
        let t_world_engine = random_engine_pose(&base, &mut rng);
        let s = moved_engine_scene(&base, &t_world_engine);
        let world = world_from_scene(
            arm.collision.clone(),
            arm.t_world_base,
            &s,
            ObstacleModel::ExactEngine,
            &["cap"],
        )
        .unwrap();
        match plan_funnel_insertion(&arm, &world, "engine", &t_world_engine, &q_start(&s), &settings, &params)
        {
            Ok(ins) => insertion_checks(&arm, &s, &ins, &params),
            Err(e) => failures.push(format!("trial {trial}: {e}")),
        }
    }
    assert!(failures.is_empty(), "{} of 50 failed:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn unreachable_engine_fails_with_a_reason() {
    let base = scene();
    let arm = arm_for(&base);
    let t_world_engine = Isometry3::translation(2.5, 0.0, 0.72);
    let s = moved_engine_scene(&base, &t_world_engine);
    let world: CollisionWorld =
        world_from_scene(arm.collision.clone(), arm.t_world_base, &s, ObstacleModel::ExactEngine, &[])
            .unwrap();
    let settings = PlannerSettings::for_arm(&arm);
    let e = plan_cap_grasp(
        &arm,
        &world,
        "engine",
        "cap",
        &t_world_engine,
        &q_start(&s),
        &settings,
        &CapGraspParams::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("no IK solution"), "{e}");
    let _ = hull_shape("cap", &cap_mesh()).unwrap();
}
#[test]
fn level_hold_insertion_takes_the_elbow_up_branch() {
    // A placement (oracle seed 21 of `dsr trial`) where every IK answer seeded from the start posture is a
    // folded arm whose joint move sweeps the forearm within the margin of the head's Kinect, or whose hand
    // comes from over the cylinder head; the elbow-up seed's answers come from the open side.
    let base = scene();
    let arm = arm_for(&base);
    let t_world_engine = Isometry3::from_parts(
        Translation3::new(0.6935673718515097, 0.03550485914742266, 0.72),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            0.9676892631587811,
            0.0,
            0.0,
            -0.25214577126578036,
        )),
    );
    let s = moved_engine_scene(&base, &t_world_engine);
    let world =
        world_from_scene(arm.collision.clone(), arm.t_world_base, &s, ObstacleModel::ExactEngine, &["cap"])
            .unwrap();
    let settings = PlannerSettings::for_arm(&arm);
    let params =
        InsertionParams { t_tcp_funnel: t_tcp_funnel(80f64.to_radians()), ..InsertionParams::default() };
    let ins =
        plan_funnel_insertion(&arm, &world, "engine", &t_world_engine, &q_start(&s), &settings, &params)
            .unwrap();
    insertion_checks(&arm, &s, &ins, &params);
    // The hand points away from the robot over the crankcase's low side (engine −x towards +x), not back
    // over the barrel.
    let q = ins.plan.positions_at_end_of("insert").unwrap();
    let approach = t_world_engine.rotation.inverse() * (arm.world_tcp(&q).rotation * Vector3::z());
    assert!(approach.x > 0.3, "approach direction in the engine frame {approach}");
}
