//! World-level properties: resting objects do not drift, runs are bitwise reproducible, snapshots restore
//! exactly, and the engine is heavy but movable.

mod physics_support;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use physics_support::*;
use scenes::objects::ObjectKind;
use sim::physics::setup::object_of_kind;
use sim::physics::{GripperAction, PhysicsParams};

#[test]
fn dropped_object_settles_without_drift() {
    // A box dropped from 5 cm, tilted, onto the table; after it settles it must not creep.
    let kind = ObjectKind::Box { size: [0.06, 0.04, 0.05] };
    let t = Isometry3::from_parts(
        nalgebra::Translation3::new(0.95, 0.35, 0.72 + 0.08),
        UnitQuaternion::from_euler_angles(0.3, 0.2, 0.5),
    );
    let mut w = task_world(false, vec![object_of_kind("box", &kind, t)]);
    w.run_for(1.5);
    let settled = w.object_pose("box").unwrap();
    assert!(settled.translation.z < 0.72 + 0.04, "box did not land: {:?}", settled.translation);
    w.run_for(10.0);
    let end = w.object_pose("box").unwrap();
    let drift = (end.translation.vector - settled.translation.vector).norm();
    let turn = end.rotation.angle_to(&settled.rotation);
    eprintln!("drift over 10 s: {:.4} mm, {:.5} deg", drift * 1e3, turn.to_degrees());
    assert!(drift < 1e-4, "drift {:.4} mm", drift * 1e3);
    assert!(turn < 1e-3);
}

#[test]
fn a_flat_wrench_rests_without_walking() {
    // A thin steel wrench laid flat on the table: its 23-gon underside must carry it (it rocked on one end of
    // that face and walked 10 mm in 3 s while parry touched it with the face's first four vertices only).
    let kind = ObjectKind::Wrench { length: 0.2 };
    let t = Isometry3::from_parts(
        nalgebra::Translation3::new(0.95, -0.3, 0.72 + 0.002),
        UnitQuaternion::from_euler_angles(0.0, 0.0, -0.8),
    );
    let mut w = task_world(false, vec![object_of_kind("wrench", &kind, t)]);
    w.run_for(0.5);
    let settled = w.object_pose("wrench").unwrap();
    w.run_for(3.0);
    let end = w.object_pose("wrench").unwrap();
    let drift = (end.translation.vector - settled.translation.vector).norm();
    let turn = end.rotation.angle_to(&settled.rotation);
    eprintln!("wrench drift over 3 s: {:.4} mm, {:.5} deg", drift * 1e3, turn.to_degrees());
    assert!(drift < 1e-4, "drift {:.4} mm", drift * 1e3);
    assert!(turn < 1e-3);
}

/// Descends above the cap and closes the gripper in the air (the fingers run from the open stop to the
/// closed one) for `seconds`; the state bits and the gripper opening (m) at the end.
fn scripted_run(seconds: f64, params: PhysicsParams) -> (Vec<u64>, f64) {
    let system = robots::models::system();
    let mut w = task_world_with(true, vec![], &Q_READY, params);
    let p = (t_world_port() * scenes::objects::cap::t_cap_grasp()).translation.vector;
    let mut plan = CartesianPlan::new(Q_READY);
    plan.move_to(top_down(p + Vector3::new(0.0, 0.0, 0.12)), 0.3).gripper(GripperAction::Close);
    let _ = &system;
    w.set_plan(plan.build()).unwrap();
    w.run_for(seconds);
    (w.state_bits(), w.gripper_opening_m().unwrap())
}

#[test]
fn same_inputs_give_bitwise_identical_states() {
    let a = scripted_run(1.5, PhysicsParams::default());
    let b = scripted_run(1.5, PhysicsParams::default());
    assert_eq!(a, b);
}

#[test]
fn limits_only_near_them_change_nothing() {
    // The fingers leave the open stop and reach the closed one: both limits go in and out of the solver.
    let near = PhysicsParams { limits_near_only: true, ..PhysicsParams::default() };
    let always = PhysicsParams { limits_near_only: false, ..PhysicsParams::default() };
    let (a, opening) = scripted_run(4.0, near);
    assert!(opening < 1e-3, "the gripper did not close: {opening} m");
    assert_eq!(a, scripted_run(4.0, always).0);
}

#[test]
fn snapshot_restore_replays_bit_for_bit() {
    let mut w = task_world(true, vec![]);
    let p = (t_world_port() * scenes::objects::cap::t_cap_grasp()).translation.vector;
    let mut plan = CartesianPlan::new(Q_READY);
    plan.move_to(top_down(p + Vector3::new(0.0, 0.0, 0.12)), 0.3).gripper(GripperAction::Close);
    w.set_plan(plan.build()).unwrap();
    w.run_for(0.5);
    let snap = w.snapshot();
    w.run_for(0.7);
    let first = w.state_bits();
    let t_first = w.time_s();
    w.restore(&snap);
    w.run_for(0.7);
    assert_eq!(w.time_s(), t_first);
    assert_eq!(w.state_bits(), first, "restored run diverged");
}

#[test]
fn engine_is_heavy_but_moves_when_pushed_hard() {
    let push = |f: f64| {
        let mut w = task_world(false, vec![]);
        w.run_for(0.1);
        let e0 = w.object_pose("engine").unwrap();
        let p = Point3::from(t_world_engine().translation.vector + Vector3::new(0.0, 0.0, 0.08));
        w.set_object_force("engine", &Vector3::new(0.0, f, 0.0), &p).unwrap();
        w.run_for(0.5);
        let e = w.object_pose("engine").unwrap();
        (e.translation.vector - e0.translation.vector).norm()
    };
    let (gentle, hard) = (push(40.0), push(400.0));
    eprintln!("engine: 40 N -> {:.3} mm, 400 N -> {:.1} mm", gentle * 1e3, hard * 1e3);
    assert!(gentle < 1e-4, "a 40 N push moved the engine {gentle} m");
    assert!(hard > 0.01, "a 400 N push moved the engine only {hard} m");
}

/// Contacts of resting objects are carried over from the step they were last solved in, not summed every
/// step: the recorded contacts equal a fresh sum over every collider pair at every step, while objects fall
/// asleep, while the arm moves, and after a restore.
#[test]
fn carried_over_resting_contacts_equal_a_fresh_sum() {
    let sorted = |mut v: Vec<sim::physics::world::ContactNow>| {
        v.sort_by_key(|c| (c.a, c.b));
        v
    };
    let check = |w: &sim::physics::PhysicsWorld| {
        let (now, fresh) = (sorted(w.contacts_now().to_vec()), sorted(w.summed_contacts()));
        assert_eq!(now.len(), fresh.len(), "step {}: {now:?} vs {fresh:?}", w.steps());
        for (x, y) in now.iter().zip(&fresh) {
            assert_eq!((x.a, x.b), (y.a, y.b), "step {}", w.steps());
            assert!((x.force_n - y.force_n).abs() <= 1e-9 * y.force_n.abs().max(1.0), "step {}", w.steps());
        }
    };
    let mut w = task_world(true, vec![]);
    let mut slept = false;
    for _ in 0..600 {
        w.step();
        check(&w);
        slept |= w.awake_objects() == 0;
    }
    assert!(slept, "the engine and cap never fell asleep: nothing was carried over");
    let snap = w.snapshot();
    w.set_plan(sim::physics::bench::sway_plan(&w, 0.5)).unwrap();
    for _ in 0..300 {
        w.step();
        check(&w);
    }
    w.restore(&snap);
    for _ in 0..50 {
        w.step();
        check(&w);
    }
    assert!(!w.contacts_now().is_empty());
}
