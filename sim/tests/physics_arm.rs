//! The arm tracks a joint trajectory: flange within 1 mm of the forward kinematics of the commanded joints.

mod physics_support;

use nalgebra::Vector3;
use physics_support::*;
use robots::models::names;
use sim::physics::{ArmServo, ControlPlan, JointKnot, JointPath, PhysicsParams};

#[test]
fn flange_tracks_a_trajectory_within_a_millimetre() {
    let system = robots::models::system();
    let mut w = task_world(false, vec![]);
    let start = fk_tcp(&system, &Q_READY);
    let mut plan = CartesianPlan::new(Q_READY);
    plan.move_to(top_down(Vector3::new(0.55, 0.10, 1.05)), 0.2)
        .move_to(top_down(Vector3::new(0.65, -0.10, 0.95)), 0.2)
        .move_to(start, 0.3);
    let plan = plan.build();
    w.set_plan(plan.clone()).unwrap();
    let flange = system.tree.link_id(names::FLANGE).unwrap();
    let (mut q, mut qd) = (Vec::new(), Vec::new());
    let mut worst: f64 = 0.0;
    let mut travelled = 0.0;
    let mut last = w.link_pose(names::FLANGE).unwrap().translation.vector;
    while w.time_s() < plan.end_time() + 0.5 {
        w.step();
        plan.arm.sample(w.time_s(), &mut q, &mut qd);
        let arm: [f64; 7] = q.clone().try_into().unwrap();
        let want = system.tree.link_pose(&robots::SystemModel::compose_q(HEAD, &arm, 0.085), flange);
        let got = w.link_pose(names::FLANGE).unwrap();
        worst = worst.max((want.translation.vector - got.translation.vector).norm());
        travelled += (got.translation.vector - last).norm();
        last = got.translation.vector;
    }
    eprintln!("flange: worst tracking error {:.3} mm over {:.3} m", worst * 1e3, travelled);
    assert!(travelled > 0.4, "the arm barely moved ({travelled} m)");
    assert!(worst < 1e-3, "flange tracking error {:.3} mm", worst * 1e3);
}

/// Both servo models track: the implicit joint springs (the default) and rapier's joint motors.
#[test]
fn the_motor_servo_tracks_too() {
    let params = PhysicsParams { arm_servo: ArmServo::Motor, ..PhysicsParams::default() };
    let mut w = task_world_with(false, vec![], &Q_READY, params);
    let names = w.arm_joint_names();
    let q0 = w.arm_positions();
    let target: Vec<f64> = q0.iter().map(|q| q + 0.2).collect();
    let knots = vec![
        JointKnot { time_s: 0.0, positions: q0.clone(), velocities: vec![0.0; 7] },
        JointKnot { time_s: 1.0, positions: target.clone(), velocities: vec![0.0; 7] },
    ];
    w.set_plan(ControlPlan { arm: JointPath { joint_names: names, knots }, gripper: vec![] }).unwrap();
    w.run_for(1.3);
    let worst = w.arm_positions().iter().zip(&target).map(|(q, t)| (q - t).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-3, "motor servo: joint error {worst:.2e} rad after the move");
}

/// A servo asked for more than a joint's effort limit gives the limit, not more: wrist joint A7 (40 N·m,
/// inertia about its axis at least the 0.05 kg·m² armature) commanded to jump by 1 rad can turn at most
/// ½·(40 / 0.05)·t² in t; an unlimited 80 Hz servo would be most of the way there within 20 ms.
#[test]
fn a_servo_asked_for_more_than_its_effort_is_limited_to_it() {
    for servo in [ArmServo::ImplicitSpring, ArmServo::Motor] {
        let params = PhysicsParams { arm_servo: servo, ..PhysicsParams::default() };
        let armature = params.arm_armature;
        let mut w = task_world_with(false, vec![], &Q_READY, params);
        let names = w.arm_joint_names();
        let q0 = w.arm_positions();
        let mut jump = q0.clone();
        jump[6] += 1.0;
        let knots = vec![
            JointKnot { time_s: 0.0, positions: jump.clone(), velocities: vec![0.0; 7] },
            JointKnot { time_s: 1.0, positions: jump, velocities: vec![0.0; 7] },
        ];
        w.set_plan(ControlPlan { arm: JointPath { joint_names: names, knots }, gripper: vec![] }).unwrap();
        let t = 0.02;
        w.run_for(t);
        let moved = w.arm_positions()[6] - q0[6];
        let bound = 0.5 * (40.0 / armature) * t * t;
        eprintln!("{servo:?}: A7 moved {moved:.4} rad in {t} s (effort-limited bound {bound:.4})");
        assert!(moved > 0.2 * bound, "{servo:?}: A7 barely moved ({moved} rad)");
        assert!(moved <= bound * 1.05, "{servo:?}: A7 moved {moved:.4} rad > {bound:.4}: effort not limited");
    }
}
