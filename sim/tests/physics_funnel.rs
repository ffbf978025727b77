//! Funnel insertion into the fill port, scored from the physics state: aimed at the true port the tip goes
//! 21 mm in; aimed 4 mm to the side (3.5 mm clearance) the tip lands on the rim.
//!
//! The funnel starts in the open hand in the insertion trials' in-hand pose (a side grasp on the collar, its
//! axis at [`HOLD_PHI_RAD`] from the approach axis, `planning::tasks::t_tcp_funnel`), clear of the palm and
//! the finger links, the pads [`PAD_GAP_M`] outside the collar's flats; the pads close on it at the 2F-85's
//! speed and grip force (the grasp itself is the cap test's subject). Plans come from the test support's IK.

mod physics_support;

use nalgebra::{Isometry3, Vector3};
use physics_support::*;
use robots::models::names;
use scenes::objects::{engine, funnel, ObjectKind};
use sim::physics::grasp::{run_grasp_settle, GraspSettle};
use sim::physics::setup::{hand_clearance, object_of_kind, open_pads_around, system_world, HandClearance};
use sim::physics::{GripperAction, PhysicsParams, PhysicsWorld};
use sim::scoring::{score_funnel_insertion, FunnelFailure, FunnelScore, TrialMonitor};

/// Angle between the held funnel's axis and the approach axis (rad): the insertion trials' 80°
/// (`FUNNEL_HOLD_PHI_RAD` of the `dsr` trials), where the bowl clears the palm and the finger links.
const HOLD_PHI_RAD: f64 = 80.0 * std::f64::consts::PI / 180.0;

/// Gap between each pad and the collar's flat when the world starts (m), as in the trials.
const PAD_GAP_M: f64 = 0.0002;

/// Rotation of the hand about the port axis (rad), from the pose whose tcp z points back at the robot (−x).
const HAND_YAW_RAD: f64 = 1.5 * std::f64::consts::PI;

/// Funnel in the tcp frame when held by its collar (the planner's in-hand pose).
fn t_tcp_funnel() -> Isometry3<f64> {
    planning::tasks::t_tcp_funnel(HOLD_PHI_RAD)
}

/// Everything an insertion measured: the start clearance, the grasp's settle and the score.
struct Insertion {
    clearance: HandClearance,
    settle: GraspSettle,
    score: FunnelScore,
}

/// Runs an insertion with the tcp planned for the port at its true pose + `offset` (world, m), the funnel in
/// the hand placed by `place` (given the tcp pose, it returns the funnel's world pose and the finger travel).
fn insert_with(offset: Vector3<f64>, place: impl Fn(&Isometry3<f64>) -> (Isometry3<f64>, f64)) -> Insertion {
    let system = robots::models::system();
    let t_tcp_tip = t_tcp_funnel() * funnel::t_funnel_tip();
    let believed_port = t_world_port().translation.vector + offset;
    // Tip on the port axis 5 mm above the rim, pointing down the axis (port z is up, the tip's z out of it),
    // turned about the axis so that the hand comes in from the side (tcp z towards +y, 10° down): the port
    // is too close to the robot for a hand reaching straight out, and pointing back at the robot folds the
    // elbow to its limit.
    let tip_above = Isometry3::rotation(Vector3::z() * HAND_YAW_RAD) * top_down(Vector3::zeros());
    let tip_above =
        Isometry3::from_parts((believed_port + Vector3::new(0.0, 0.0, 0.005)).into(), tip_above.rotation);
    let above = tip_above * t_tcp_tip.inverse();
    let q0 = ik(&system, &above, &Q_READY);
    let t_world_tcp = fk_tcp(&system, &q0);
    let ik_err = (t_world_tcp.translation.vector - above.translation.vector).norm();
    assert!(ik_err < 1e-5, "IK for the start pose is {:.2} mm off (q {q0:?})", ik_err * 1e3);
    let (t_world_funnel, travel) = place(&t_world_tcp);
    let objects = vec![
        object_of_kind("table", &ObjectKind::Table, t_world_table()),
        object_of_kind("engine", &ObjectKind::Engine, t_world_engine()),
        object_of_kind("funnel", &ObjectKind::Funnel, t_world_funnel),
    ];
    let mut spec = system_world(&system, Isometry3::identity(), HEAD, &q0, objects).unwrap();
    open_pads_around(&mut spec, travel, 0.0).unwrap();
    let mut w = PhysicsWorld::new(&spec, PhysicsParams::default()).unwrap();
    let clearance = hand_clearance(&w, "funnel").unwrap();
    let mut hold = CartesianPlan::new(q0);
    hold.gripper(GripperAction::Close).wait(0.3);
    w.set_plan(hold.build()).unwrap();
    let settle = run_grasp_settle(&mut w, "funnel", names::TCP).unwrap();
    let t_tcp_funnel_grasped = w.link_pose(names::TCP).unwrap().inverse() * w.object_pose("funnel").unwrap();
    let mut monitor = TrialMonitor::new(&w, "funnel", "engine").unwrap();
    let mut plan = CartesianPlan::new(q0);
    // Straight down the port axis: 5 mm to the rim, 25 mm in.
    plan.move_to(Isometry3::translation(0.0, 0.0, -0.030) * above, 0.01).wait(0.3);
    w.set_plan(plan.build()).unwrap();
    let tip = funnel::t_funnel_tip();
    let port = engine::t_engine_port();
    monitor.run_plan(&mut w, 0.0, Some((&tip, &port)));
    let score = score_funnel_insertion(
        &w,
        &monitor,
        &tip,
        &port,
        engine::PORT_RADIUS_M,
        funnel::FUNNEL_TIP_OUTER_RADIUS_M,
        names::TCP,
        &t_tcp_funnel_grasped,
    )
    .unwrap();
    Insertion { clearance, settle, score }
}

/// The funnel in the planner's in-hand pose, pads [`PAD_GAP_M`] outside the collar.
fn held(t_world_tcp: &Isometry3<f64>) -> (Isometry3<f64>, f64) {
    (t_world_tcp * t_tcp_funnel(), funnel::FUNNEL_COLLAR_RADIUS_M + PAD_GAP_M)
}

fn insert(offset: Vector3<f64>) -> FunnelScore {
    let r = insert_with(offset, held);
    eprintln!("start clearance {:?}\ngrasp settle {:?}", r.clearance, r.settle);
    r.score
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

/// Funnel weight (N).
fn funnel_weight_n() -> f64 {
    ObjectKind::Funnel.default_physics().mass_kg * 9.81
}

/// Whether a grasp closed on the funnel without impulse: nothing but the pads touches the funnel or the robot
/// (1 N), the pads' squeeze stays below twice the two pads' grip force plus the funnel's weight (the pads
/// arrive at 50 mm/s and overshoot the 50 N squeeze by 10-25 N; the 2F-85's 235 N is far above), nothing
/// penetrates by more than the solver's allowed 0.1 mm, the fingers do not open and the funnel sits where it
/// was put (the pads close over 0.2 mm: a fall of about 0.1 mm).
fn clean_grasp(s: &GraspSettle) -> Result<(), String> {
    let grip = PhysicsParams::default().grip_force_n;
    let pad_bound = 2.0 * (2.0 * grip) + funnel_weight_n();
    let checks = [
        (s.peak_other_force_n < 1.0, format!("{:.1} N outside the pads", s.peak_other_force_n)),
        (s.peak_pad_force_n < pad_bound, format!("pads {:.1} N >= {pad_bound:.1} N", s.peak_pad_force_n)),
        (s.max_penetration_m < 1e-4, format!("penetration {:.2} mm", s.max_penetration_m * 1e3)),
        (s.opening_max_m <= s.opening_start_m + 1e-6, format!("opened to {:.2} mm", s.opening_max_m * 1e3)),
        (s.drop_m.abs() < 3e-4, format!("funnel dropped {:.2} mm", s.drop_m * 1e3)),
        (s.shift_in_hand_m < 3e-4, format!("funnel moved {:.2} mm in the hand", s.shift_in_hand_m * 1e3)),
    ];
    let bad: Vec<String> = checks.into_iter().filter(|(ok, _)| !ok).map(|(_, m)| m).collect();
    if bad.is_empty() {
        Ok(())
    } else {
        Err(bad.join("; "))
    }
}

#[test]
fn the_funnel_starts_clear_of_the_hand_and_the_grasp_takes_without_impulse() {
    let r = insert_with(Vector3::zeros(), held);
    eprintln!("in-hand pose: {:?}\n{:?}", r.clearance, r.settle);
    assert!(r.clearance.pad_m > 0.0 && r.clearance.pad_m < 0.001, "{:?}", r.clearance);
    assert!(r.clearance.other_m > 0.0, "{:?}", r.clearance);
    clean_grasp(&r.settle).unwrap();
    assert!(r.score.success, "{:?}", r.score);
}

#[test]
fn a_funnel_started_inside_the_palm_is_caught_by_the_grasp_check() {
    // The old placement: collar at the tcp with the funnel's axis along the approach, pads 1 mm outside the
    // collar. The bowl then lies across the palm box and the finger links; rapier throws it out with
    // kilonewton contacts and the fingers are pushed open. The checks above must see it.
    let r = insert_with(Vector3::zeros(), |t_world_tcp| {
        (t_world_tcp * funnel::t_funnel_grasp().inverse(), funnel::FUNNEL_COLLAR_RADIUS_M + 0.001)
    });
    eprintln!("axial hold: {:?}\n{:?}", r.clearance, r.settle);
    assert!(r.clearance.other_m < -1e-3, "{:?}", r.clearance);
    let err = clean_grasp(&r.settle).unwrap_err();
    assert!(r.settle.peak_other_force_n > 100.0, "{err}");
}

#[test]
fn the_trials_hold_angles_start_clear_of_the_gripper() {
    // The insertion trials hold the funnel at 80° and fall back to 75° (`dsr` trial.rs); both in-hand poses
    // must leave the bowl clear of the palm and the finger links with the pads open around the collar (the
    // bowl's edge is 5.6 mm from gripper_base at 80°, 1.0 mm at 75°).
    let system = robots::models::system();
    for deg in [75.0f64, 80.0] {
        let t_tcp_funnel = planning::tasks::t_tcp_funnel(deg.to_radians());
        let t_world_tcp = fk_tcp(&system, &Q_READY);
        let objects = vec![object_of_kind("funnel", &ObjectKind::Funnel, t_world_tcp * t_tcp_funnel)];
        let mut spec = system_world(&system, Isometry3::identity(), HEAD, &Q_READY, objects).unwrap();
        open_pads_around(&mut spec, funnel::FUNNEL_COLLAR_RADIUS_M, PAD_GAP_M).unwrap();
        let w = PhysicsWorld::new(&spec, PhysicsParams::default()).unwrap();
        let c = hand_clearance(&w, "funnel").unwrap();
        eprintln!("{deg}°: {c:?}");
        assert!((c.pad_m - PAD_GAP_M).abs() < 1e-6, "{deg}°: {c:?}");
        assert!(c.other_m > 0.0005, "{deg}°: {c:?}");
    }
}
