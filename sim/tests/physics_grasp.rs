//! Cap grasps, scored from the physics state: the true cap pose lifts the cap and holds it while the arm
//! moves it at 0.2 m/s; a grasp aimed 6 mm to the side (along the closing direction) misses.
//!
//! Plans come from a damped-least-squares IK in the test support (planning is not wired in yet).

mod physics_support;

use nalgebra::{Isometry3, Vector3};
use physics_support::*;
use sim::physics::{GripperAction, PhysicsWorld};
use sim::scoring::{score_cap_grasp, CapGraspFailure, CapGraspScore, TrialMonitor};

/// The cap's seated pose in the world.
fn seat() -> Isometry3<f64> {
    t_world_engine() * scenes::objects::t_engine_cap_seated()
}

/// Top-down grasp aimed at the cap's grasp frame believed at `seat + offset`: start 10 cm above, descend,
/// close, lift 10 cm. Returns the world, its monitor and the plan builder's final tcp pose.
fn grasp(offset: Vector3<f64>) -> (PhysicsWorld, TrialMonitor, CapGraspScore) {
    let system = robots::models::system();
    let believed = Isometry3::from_parts((seat().translation.vector + offset).into(), seat().rotation);
    let p = (believed * scenes::objects::cap::t_cap_grasp()).translation.vector;
    let above = top_down(p + Vector3::new(0.0, 0.0, 0.10));
    let q0 = ik(&system, &above, &Q_READY);
    let mut w = task_world_at(true, vec![], &q0);
    w.run_for(0.1);
    w.reset_pair_stats();
    let mut plan = CartesianPlan::new(q0);
    plan.move_to(top_down(p), 0.05)
        .wait(0.1)
        .gripper(GripperAction::Close)
        .wait(0.8)
        .move_to(above, 0.05)
        .wait(0.2);
    w.set_plan(plan.build()).unwrap();
    let mut monitor = TrialMonitor::new(&w, "cap", "engine").unwrap();
    monitor.run_plan(&mut w, 0.0, None);
    let score = score_cap_grasp(&w, &monitor, &seat()).unwrap();
    (w, monitor, score)
}

#[test]
fn true_pose_grasp_lifts_the_cap_and_holds_it_while_moving() {
    let (mut w, mut monitor, score) = grasp(Vector3::zeros());
    eprintln!("true pose: {score:?}");
    assert!(score.success, "{score:?}");
    assert!(score.lift_m > 0.09);
    // Move the held cap back and forth at 0.2 m/s (peak) for 5 s; it must not slip more than 1 mm in the hand.
    let q_now: [f64; 7] = w.arm_positions().try_into().unwrap();
    let mut plan = CartesianPlan::new(q_now);
    let start = plan.pose();
    let a = Isometry3::from_parts(
        (start.translation.vector + Vector3::new(-0.08, 0.12, 0.05)).into(),
        start.rotation,
    );
    let b = Isometry3::from_parts(
        (start.translation.vector + Vector3::new(0.05, -0.10, -0.03)).into(),
        start.rotation,
    );
    plan.move_to(a, 0.2).move_to(b, 0.2).move_to(a, 0.2).move_to(start, 0.2);
    let plan = plan.build();
    assert!(plan.end_time() > 4.5, "motion too short: {} s", plan.end_time());
    let t_tcp_cap0 = w.link_pose("tcp").unwrap().inverse() * w.object_pose("cap").unwrap();
    w.set_plan(plan).unwrap();
    let mut worst: f64 = 0.0;
    let mut peak_speed: f64 = 0.0;
    let end = w.plan_end_s();
    while w.time_s() < end {
        w.step();
        monitor.observe(&w, None);
        let t_tcp_cap = w.link_pose("tcp").unwrap().inverse() * w.object_pose("cap").unwrap();
        worst = worst.max((t_tcp_cap.translation.vector - t_tcp_cap0.translation.vector).norm());
        peak_speed = peak_speed.max(w.object_velocity("cap").unwrap().norm());
    }
    let score = score_cap_grasp(&w, &monitor, &seat()).unwrap();
    eprintln!("moving: slip {:.3} mm, peak cap speed {:.3} m/s, {score:?}", worst * 1e3, peak_speed);
    assert!(peak_speed > 0.18, "cap moved at only {peak_speed} m/s");
    assert!(worst < 1e-3, "cap slipped {:.3} mm in the hand", worst * 1e3);
    assert!(score.success, "{score:?}");
}

#[test]
fn six_mm_sideways_grasp_misses() {
    let (_, _, score) = grasp(Vector3::new(0.0, 0.006, 0.0));
    eprintln!("6 mm offset: {score:?}");
    assert!(!score.success);
    assert!(score.lift_m < 0.005, "{score:?}");
    assert_eq!(score.failure, Some(CapGraspFailure::Missed), "{score:?}");
}
