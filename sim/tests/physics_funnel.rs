//! Funnel insertion into the fill port, scored from the physics state: aimed at the true port the tip goes
//! 21 mm in; aimed 4 mm to the side (3.5 mm clearance) the tip lands on the rim.
//!
//! The funnel starts between the nearly closed pads (the grasp itself is the cap test's subject); plans come
//! from the test support's IK.

mod physics_support;

use nalgebra::{Isometry3, Vector3};
use physics_support::*;
use robots::models::names;
use scenes::objects::{engine, funnel, ObjectKind};
use sim::physics::setup::{object_of_kind, system_world};
use sim::physics::{GripperAction, PhysicsParams, PhysicsWorld};
use sim::scoring::{score_funnel_insertion, FunnelFailure, FunnelScore, TrialMonitor};

/// Funnel in the tcp frame when held by its collar, tip along the approach (tcp z).
fn t_tcp_funnel() -> Isometry3<f64> {
    funnel::t_funnel_grasp().inverse()
}

fn insert(offset: Vector3<f64>) -> FunnelScore {
    let system = robots::models::system();
    let tip_in_tcp = (t_tcp_funnel() * funnel::t_funnel_tip()).translation.vector;
    let believed_port = t_world_port().translation.vector + offset;
    // tcp above the port so that the tip is 5 mm above the rim.
    let above = top_down(believed_port + Vector3::new(0.0, 0.0, tip_in_tcp.norm() + 0.005));
    let q0 = ik(&system, &above, &Q_READY);
    let t_world_tcp = fk_tcp(&system, &q0);
    let mut objects = vec![
        object_of_kind("table", &ObjectKind::Table, t_world_table()),
        object_of_kind("engine", &ObjectKind::Engine, t_world_engine()),
        object_of_kind("funnel", &ObjectKind::Funnel, t_world_tcp * t_tcp_funnel()),
    ];
    objects.truncate(3);
    let mut spec = system_world(&system, Isometry3::identity(), HEAD, &q0, objects).unwrap();
    // Pads 1 mm outside the collar, so the grasp closes at once.
    for (n, v) in spec.initial_positions.iter_mut() {
        if n == names::JOINT_GRIPPER {
            *v = scenes::objects::funnel::FUNNEL_COLLAR_RADIUS_M + 0.001;
        }
    }
    let mut w = PhysicsWorld::new(&spec, PhysicsParams::default()).unwrap();
    let mut hold = CartesianPlan::new(q0);
    hold.gripper(GripperAction::Close).wait(0.3);
    w.set_plan(hold.build()).unwrap();
    w.run_plan(0.0);
    let t_tcp_funnel_grasped = w.link_pose(names::TCP).unwrap().inverse() * w.object_pose("funnel").unwrap();
    let mut monitor = TrialMonitor::new(&w, "funnel", "engine").unwrap();
    let mut plan = CartesianPlan::new(q0);
    plan.move_to(top_down(above.translation.vector - Vector3::new(0.0, 0.0, 0.030)), 0.01).wait(0.3);
    w.set_plan(plan.build()).unwrap();
    let tip = funnel::t_funnel_tip();
    let port = engine::t_engine_port();
    monitor.run_plan(&mut w, 0.0, Some((&tip, &port)));
    score_funnel_insertion(
        &w,
        &monitor,
        &tip,
        &port,
        engine::PORT_RADIUS_M,
        funnel::FUNNEL_TIP_OUTER_RADIUS_M,
        names::TCP,
        &t_tcp_funnel_grasped,
    )
    .unwrap()
}

#[test]
fn true_port_pose_inserts() {
    let score = insert(Vector3::zeros());
    eprintln!("true pose: {score:?}");
    assert!(score.success, "{score:?}");
    assert!(score.tip_depth_m >= 0.021);
}

#[test]
fn four_mm_offset_hits_the_rim() {
    let score = insert(Vector3::new(0.004, 0.0, 0.0));
    eprintln!("4 mm offset: {score:?}");
    assert!(!score.success, "{score:?}");
    assert!(score.tip_depth_m < 0.001, "tip went in: {score:?}");
    assert_eq!(score.failure, Some(FunnelFailure::RimCollision), "{score:?}");
}

#[test]
fn offset_within_the_clearance_still_inserts() {
    // 3.5 mm radial clearance between tip and bore: a 2.5 mm error still goes in, so the 4 mm failure above
    // is the geometry's, not a threshold's.
    let score = insert(Vector3::new(0.0025, 0.0, 0.0));
    eprintln!("2.5 mm offset: {score:?}");
    assert!(score.success, "{score:?}");
}
