//! MuJoCo against rapier on the same world spec, plan and scoring code (feature `mujoco`): a scripted cap
//! grasp and a funnel insertion from the true poses (the funnel in the trials' in-hand pose, the gripper's
//! collision shapes all there) reach the same outcome in both engines with end poses within 5 mm, and a
//! dropped object settles in MuJoCo without drift.
//!
//! Needs libmujoco 3.17.0: `MUJOCO_DYNAMIC_LINK_DIR` at build time and `LD_LIBRARY_PATH` at run time
//! (`tools/mujoco/install.sh` prints the folder).

mod physics_support;

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use physics_support::*;
use robots::models::names;
use scenes::objects::{engine, funnel, ObjectKind};
use sim::mujoco::MujocoWorld;
use sim::physics::setup::{hand_clearance, object_of_kind, system_world};
use sim::physics::{ControlPlan, GripperAction, PhysicsParams, PhysicsWorld, WorldSpec};
use sim::scoring::{
    score_cap_grasp, score_funnel_insertion, CapGraspScore, FunnelScore, ScoredWorld, TrialMonitor,
};

/// End poses of the two engines may differ by this much (m).
const POSE_AGREEMENT_M: f64 = 0.005;

fn seat() -> Isometry3<f64> {
    t_world_engine() * scenes::objects::t_engine_cap_seated()
}

fn task_spec(with_cap: bool, extra: Vec<sim::physics::ObjectSpec>, q0: &[f64; 7]) -> WorldSpec {
    let system = robots::models::system();
    let mut objects = vec![
        object_of_kind("table", &ObjectKind::Table, t_world_table()),
        object_of_kind("engine", &ObjectKind::Engine, t_world_engine()),
    ];
    if with_cap {
        objects.push(object_of_kind("cap", &ObjectKind::Cap, seat()));
    }
    objects.extend(extra);
    system_world(&system, Isometry3::identity(), HEAD, q0, objects).unwrap()
}

/// The scripted top-down cap grasp of the rapier tests (descend, close, lift 10 cm), aimed at the true cap.
fn cap_grasp_plan() -> ([f64; 7], ControlPlan) {
    let system = robots::models::system();
    let p = (seat() * scenes::objects::cap::t_cap_grasp()).translation.vector;
    let above = top_down(p + Vector3::new(0.0, 0.0, 0.10));
    let q0 = ik(&system, &above, &Q_READY);
    let mut plan = CartesianPlan::new(q0);
    plan.move_to(top_down(p), 0.05)
        .wait(0.1)
        .gripper(GripperAction::Close)
        .wait(0.8)
        .move_to(above, 0.05)
        .wait(0.2);
    (q0, plan.build())
}

/// Runs the grasp in one engine: settle 0.1 s, install the plan, watch and score.
fn run_grasp<W: ScoredWorld>(
    w: &mut W,
    set_plan: impl FnOnce(&mut W, ControlPlan),
    plan: ControlPlan,
) -> (CapGraspScore, Isometry3<f64>) {
    for _ in 0..100 {
        w.step();
    }
    set_plan(w, plan);
    let mut monitor = TrialMonitor::new(w, "cap", "engine").unwrap();
    monitor.run_plan(w, 0.0, None);
    let score = score_cap_grasp(w, &monitor, &seat()).unwrap();
    (score, w.object_pose("cap").unwrap())
}

#[test]
fn mujoco_world_has_the_rapier_worlds_owners_and_masses() {
    let spec = task_spec(true, vec![], &Q_READY);
    let r = PhysicsWorld::new(&spec, PhysicsParams::default()).unwrap();
    let m = MujocoWorld::new(&spec, PhysicsParams::default()).unwrap();
    assert_eq!(r.owners(), m.owners());
    for name in ["engine", "cap"] {
        let (a, b) = (r.object_mass(name).unwrap(), m.object_mass(name).unwrap());
        assert!((a - b).abs() < 0.01 * a, "{name}: rapier {a} kg, mujoco {b} kg");
    }
    for link in [names::TCP, names::LEFT_PAD, names::RIGHT_PAD] {
        let d = r.link_pose(link).unwrap().inverse() * m.link_pose(link).unwrap();
        assert!(d.translation.vector.norm() < 1e-9, "{link}: {d:?}");
        assert!(d.rotation.angle() < 1e-9, "{link}: {d:?}");
    }
}

#[test]
fn cap_grasp_agrees_across_engines() {
    let (q0, plan) = cap_grasp_plan();
    let spec = task_spec(true, vec![], &q0);
    let mut r = PhysicsWorld::new(&spec, PhysicsParams::default()).unwrap();
    let (rs, r_cap) = run_grasp(&mut r, |w, p| w.set_plan(p).unwrap(), plan.clone());
    let mut m = MujocoWorld::new(&spec, PhysicsParams::default()).unwrap();
    let (ms, m_cap) = run_grasp(&mut m, |w, p| w.set_plan(p).unwrap(), plan);
    let d = (r_cap.translation.vector - m_cap.translation.vector).norm();
    eprintln!("rapier: {rs:?}\nmujoco: {ms:?}\ncap end poses {:.2} mm apart", d * 1e3);
    assert!(rs.success, "rapier: {rs:?}");
    assert_eq!(rs.success, ms.success, "outcomes differ: rapier {rs:?}, mujoco {ms:?}");
    assert_eq!(rs.failure, ms.failure);
    assert!(d < POSE_AGREEMENT_M, "cap end poses {:.2} mm apart", d * 1e3);
}

/// The funnel insertion of the rapier tests (`physics_funnel`) from the true port pose: the funnel in the
/// trials' in-hand pose (side grasp on the collar at 80° from the approach, clear of the palm and the finger
/// links, every gripper collision shape kept), the pads 0.2 mm outside the collar, the tip 5 mm above the
/// rim; the grasp closes for 0.3 s, then the tcp descends 30 mm at 10 mm/s.
fn insertion_setup() -> (WorldSpec, ControlPlan, ControlPlan) {
    let start = funnel_insertion_start(Vector3::zeros(), funnel_held_at);
    let hold = funnel_grasp_plan(start.q0);
    let plan = funnel_insert_plan(&start);
    (start.spec, hold, plan)
}

fn run_insertion<W: ScoredWorld>(
    w: &mut W,
    set_plan: impl Fn(&mut W, ControlPlan),
    hold: ControlPlan,
    plan: ControlPlan,
) -> (FunnelScore, Isometry3<f64>) {
    set_plan(w, hold);
    while w.time_s() + 0.5 * w.dt() < w.plan_end_s() {
        w.step();
    }
    let t_tcp_funnel_grasped = w.link_pose(names::TCP).unwrap().inverse() * w.object_pose("funnel").unwrap();
    let mut monitor = TrialMonitor::new(w, "funnel", "engine").unwrap();
    set_plan(w, plan);
    let (tip, port) = (funnel::t_funnel_tip(), engine::t_engine_port());
    monitor.run_plan(w, 0.0, Some((&tip, &port)));
    let score = score_funnel_insertion(
        w,
        &monitor,
        &tip,
        &port,
        engine::PORT_RADIUS_M,
        funnel::FUNNEL_TIP_OUTER_RADIUS_M,
        names::TCP,
        &t_tcp_funnel_grasped,
    )
    .unwrap();
    (score, w.object_pose("funnel").unwrap())
}

#[test]
fn funnel_insertion_agrees_across_engines() {
    let (spec, hold, plan) = insertion_setup();
    let mut r = PhysicsWorld::new(&spec, PhysicsParams::default()).unwrap();
    // The same start as the rapier tests: nothing but the pads near the funnel.
    let clearance = hand_clearance(&r, "funnel").unwrap();
    assert!(clearance.pad_m > 0.0 && clearance.other_m > 0.0, "{clearance:?}");
    let (rs, r_funnel) = run_insertion(&mut r, |w, p| w.set_plan(p).unwrap(), hold.clone(), plan.clone());
    let mut m = MujocoWorld::new(&spec, PhysicsParams::default()).unwrap();
    let (ms, m_funnel) = run_insertion(&mut m, |w, p| w.set_plan(p).unwrap(), hold, plan);
    let d = (r_funnel.translation.vector - m_funnel.translation.vector).norm();
    eprintln!("rapier: {rs:?}\nmujoco: {ms:?}\nfunnel end poses {:.2} mm apart", d * 1e3);
    assert!(rs.success, "rapier: {rs:?}");
    assert_eq!(rs.success, ms.success, "outcomes differ: rapier {rs:?}, mujoco {ms:?}");
    assert_eq!(rs.failure, ms.failure);
    assert!(d < POSE_AGREEMENT_M, "funnel end poses {:.2} mm apart", d * 1e3);
    // Both hold the funnel where the grasp put it (the oracle trials' bound over an insertion).
    for (name, score) in [("rapier", &rs), ("mujoco", &ms)] {
        assert!(
            score.slip_in_hand_m < 5e-4,
            "{name}: funnel moved {:.2} mm in the hand",
            score.slip_in_hand_m * 1e3
        );
    }
}

#[test]
fn dropped_object_settles_without_drift_in_mujoco() {
    // The rapier test's box: dropped from 8 cm, tilted, onto the table; after it settles it must not creep.
    let kind = ObjectKind::Box { size: [0.06, 0.04, 0.05] };
    let t = Isometry3::from_parts(
        nalgebra::Translation3::new(0.95, 0.35, 0.72 + 0.08),
        UnitQuaternion::from_euler_angles(0.3, 0.2, 0.5),
    );
    let spec = task_spec(false, vec![object_of_kind("box", &kind, t)], &Q_READY);
    let mut w = MujocoWorld::new(&spec, PhysicsParams::default()).unwrap();
    w.run_for(1.5);
    let settled = w.object_pose("box").unwrap();
    assert!(settled.translation.z < 0.72 + 0.04, "box did not land: {:?}", settled.translation);
    w.run_for(10.0);
    let end = w.object_pose("box").unwrap();
    let drift = (end.translation.vector - settled.translation.vector).norm();
    let turn = end.rotation.angle_to(&settled.rotation);
    eprintln!("mujoco drift over 10 s: {:.4} mm, {:.5} deg", drift * 1e3, turn.to_degrees());
    assert!(drift < 1e-4, "drift {:.4} mm", drift * 1e3);
    assert!(turn < 1e-3);
}

#[test]
fn bad_object_is_an_error_naming_it() {
    let mut bad = object_of_kind("bad_box", &ObjectKind::Box { size: [0.05, 0.05, 0.05] }, t_world_table());
    bad.mass_kg = -1.0;
    let spec = task_spec(false, vec![bad], &Q_READY);
    let err = MujocoWorld::new(&spec, PhysicsParams::default()).err().expect("negative mass accepted");
    assert!(err.to_string().contains("bad_box"), "{err}");
}
