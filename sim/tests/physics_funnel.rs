//! Funnel insertion into the fill port, scored from the physics state: aimed at the true port the tip goes
//! 21 mm in; aimed 4 mm to the side (3.5 mm clearance) the tip lands on the rim.
//!
//! The funnel starts in the open hand in the insertion trials' in-hand pose (a side grasp on the collar, its
//! axis at [`FUNNEL_HOLD_PHI_RAD`] from the approach axis, `planning::tasks::t_tcp_funnel`), clear of the
//! palm and the finger links, the pads [`FUNNEL_PAD_GAP_M`] outside the collar's flats; the pads close on it
//! at the 2F-85's speed and grip force (the grasp itself is the cap test's subject). Plans come from the
//! test support's IK (the insertion start and plans are the support's `funnel_insertion_start`,
//! `funnel_grasp_plan` and `funnel_insert_plan`, shared with the MuJoCo cross-check). A last test carries
//! the held funnel from the trials' start to above the port the way the insertion planner does and bounds
//! its motion in the hand.

mod physics_support;

use nalgebra::{Isometry3, Vector3};
use physics_support::*;
use robots::models::names;
use scenes::objects::{engine, funnel, ObjectKind};
use sim::physics::grasp::{run_grasp_settle, GraspSettle};
use sim::physics::setup::{hand_clearance, object_of_kind, open_pads_around, system_world, HandClearance};
use sim::physics::world::OwnerKind;
use sim::physics::{ControlPlan, JointKnot, JointPath, PhysicsParams, PhysicsWorld};
use sim::scoring::{score_funnel_insertion, FunnelFailure, FunnelScore, TrialMonitor};

/// Everything an insertion measured: the start clearance, the grasp's settle and the score.
struct Insertion {
    clearance: HandClearance,
    settle: GraspSettle,
    score: FunnelScore,
}

/// Runs an insertion with the tcp planned for the port at its true pose + `offset` (world, m), the funnel in
/// the hand placed by `place` (given the tcp pose, it returns the funnel's world pose and the finger travel).
fn insert_with(offset: Vector3<f64>, place: impl Fn(&Isometry3<f64>) -> (Isometry3<f64>, f64)) -> Insertion {
    let start = funnel_insertion_start(offset, place);
    let mut w = PhysicsWorld::new(&start.spec, PhysicsParams::default()).unwrap();
    let clearance = hand_clearance(&w, "funnel").unwrap();
    w.set_plan(funnel_grasp_plan(start.q0)).unwrap();
    let settle = run_grasp_settle(&mut w, "funnel", names::TCP).unwrap();
    let t_tcp_funnel_grasped = w.link_pose(names::TCP).unwrap().inverse() * w.object_pose("funnel").unwrap();
    let mut monitor = TrialMonitor::new(&w, "funnel", "engine").unwrap();
    // Straight down the port axis: 5 mm to the rim, 25 mm in.
    w.set_plan(funnel_insert_plan(&start)).unwrap();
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

fn insert(offset: Vector3<f64>) -> FunnelScore {
    let r = insert_with(offset, funnel_held_at);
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
    let r = insert_with(Vector3::zeros(), funnel_held_at);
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
        open_pads_around(&mut spec, funnel::FUNNEL_COLLAR_RADIUS_M, FUNNEL_PAD_GAP_M).unwrap();
        let w = PhysicsWorld::new(&spec, PhysicsParams::default()).unwrap();
        let c = hand_clearance(&w, "funnel").unwrap();
        eprintln!("{deg}°: {c:?}");
        assert!((c.pad_m - FUNNEL_PAD_GAP_M).abs() < 1e-6, "{deg}°: {c:?}");
        assert!(c.other_m > 0.0005, "{deg}°: {c:?}");
    }
}

/// The trials' start configuration (`ARM_Q_PARKED` of the `dsr` pipeline: arm turned aside and folded up),
/// where the funnel is put in the hand (rad).
const Q_PARKED: [f64; 7] = [-1.2, -0.6, 0.0, -1.9, 0.0, 1.0, 0.0];

/// Largest motion of the funnel's tip (and collar) in the hand over the carry (m). The planner aims the tip
/// from the in-hand pose, and the bore leaves it 3.5 mm of radial clearance: 1 mm of slip plus the 2.5 mm
/// aiming error that `offset_within_the_clearance_still_inserts` shows going in fills that clearance. (The
/// oracle trials' own bound is 0.5 mm over a whole insertion, grasp to end.)
const MAX_CARRY_SLIP_M: f64 = 0.001;

/// How far the held funnel moves in the hand while the arm carries it like the insertion trials do.
#[derive(Debug)]
struct Carry {
    /// Largest motion of the funnel's origin (collar) in the tcp frame since the grasp (m).
    origin_m: f64,
    /// Largest motion of the tip in the tcp frame (m).
    tip_m: f64,
    /// Largest rotation of the funnel in the tcp frame (rad).
    rotation_rad: f64,
    /// Peak tcp speed (m/s) and the largest acceleration over 10 ms (m/s²) of the carry.
    tcp_speed_mps: f64,
    tcp_accel_mps2: f64,
    /// How far the tcp went (straight line, m) and turned (rad) between the ends, and the carry's length (s).
    distance_m: f64,
    turn_rad: f64,
    duration_s: f64,
    /// Largest contact force on the funnel or the robot other than the pads' (N).
    other_force_n: f64,
    /// What the closing of the pads did at the start.
    settle: GraspSettle,
}

/// The arm 100 mm above the port with the tip pointing down the port axis, as the insertion planner picks
/// it: of 24 rotations of the hand about the port axis, the IK answer (seeded from [`Q_PARKED`]) nearest the
/// start in joint space. Returns the rotation (rad) and the configuration.
fn q_above_port(system: &robots::models::SystemModel) -> (f64, [f64; 7]) {
    let t_tcp_tip = t_tcp_funnel_held() * funnel::t_funnel_tip();
    let p = t_world_port().translation.vector + Vector3::new(0.0, 0.0, 0.10);
    let mut best: Option<(f64, f64, [f64; 7])> = None;
    for i in 0..24 {
        let yaw = 2.0 * std::f64::consts::PI * i as f64 / 24.0 - std::f64::consts::PI;
        let tip = Isometry3::rotation(Vector3::z() * yaw) * top_down(Vector3::zeros());
        let above = Isometry3::from_parts(p.into(), tip.rotation) * t_tcp_tip.inverse();
        let q = ik(system, &above, &Q_PARKED);
        let t = fk_tcp(system, &q);
        let err =
            (t.translation.vector - above.translation.vector).norm() + t.rotation.angle_to(&above.rotation);
        if err > 1e-6 {
            continue;
        }
        let cost: f64 = q.iter().zip(&Q_PARKED).map(|(a, b)| (a - b).abs()).sum();
        if best.as_ref().is_none_or(|b| cost < b.0) {
            best = Some((cost, yaw, q));
        }
    }
    let (_, yaw, q) = best.expect("no IK answer above the port");
    (yaw, q)
}

/// Puts the funnel in the hand at the trials' start (`Q_PARKED`, in-hand pose and pad gap of the trials),
/// closes the pads for 0.3 s, then moves the arm to 100 mm above the port (tip down the port axis) the way
/// the insertion planner's approach does: one joint-space move, quintic rest to rest, at the planner's
/// limits (`MotionLimits::planning`: half the URDF speed, 2 rad/s², 15 rad/s³), sampled every 10 ms; then
/// 0.3 s still. Records the funnel's motion in the tcp frame from the end of the grasp on.
fn carry(params: PhysicsParams) -> Carry {
    use planning::trajectory::{time_parametrise, JointSpline, MotionLimits};
    let system = robots::models::system();
    let (yaw, q_above) = q_above_port(&system);
    eprintln!("above the port: yaw {:.0} deg, q {q_above:.3?}", yaw.to_degrees());

    let t_world_tcp0 = fk_tcp(&system, &Q_PARKED);
    let spec = funnel_in_hand_world(&system, &Q_PARKED, &t_world_tcp0, funnel_held_at);
    let mut w = PhysicsWorld::new(&spec, params).unwrap();
    let clearance = hand_clearance(&w, "funnel").unwrap();
    assert!(clearance.other_m > 0.0, "{clearance:?}");
    w.set_plan(funnel_grasp_plan(Q_PARKED)).unwrap();
    let settle = run_grasp_settle(&mut w, "funnel", names::TCP).unwrap();

    let arm =
        planning::arm::Arm::iiwa(Isometry3::identity(), HEAD, robots::models::GRIPPER_MAX_OPENING_M).unwrap();
    let joint_names = arm.chain_tcp.joint_names();
    let spline = JointSpline::new(vec![Q_PARKED.to_vec(), q_above.to_vec()]);
    let traj = time_parametrise(&spline, &MotionLimits::planning(&arm.chain_tcp), 0.01, &joint_names);
    let duration_s = traj.duration();
    let mut knots: Vec<JointKnot> = traj
        .points
        .iter()
        .map(|p| JointKnot {
            time_s: p.time_s,
            positions: p.positions.clone(),
            velocities: p.velocities.clone().unwrap(),
        })
        .collect();
    knots.push(JointKnot { time_s: duration_s + 0.3, positions: q_above.to_vec(), velocities: vec![0.0; 7] });
    w.set_plan(ControlPlan { arm: JointPath { joint_names, knots }, gripper: vec![] }).unwrap();

    let in_hand =
        |w: &PhysicsWorld| w.link_pose(names::TCP).unwrap().inverse() * w.object_pose("funnel").unwrap();
    let grasped = in_hand(&w);
    let tip0 = grasped * funnel::t_funnel_tip();
    let tcp_start = w.link_pose(names::TCP).unwrap();
    let funnel_idx = w.owner_index("funnel").unwrap();
    let mut c = Carry {
        origin_m: 0.0,
        tip_m: 0.0,
        rotation_rad: 0.0,
        tcp_speed_mps: 0.0,
        tcp_accel_mps2: 0.0,
        distance_m: 0.0,
        turn_rad: 0.0,
        duration_s,
        other_force_n: 0.0,
        settle,
    };
    // Tcp positions every 10 ms for its speed and acceleration.
    let mut samples: Vec<Vector3<f64>> = vec![tcp_start.translation.vector];
    let end = w.plan_end_s();
    let mut k = 0usize;
    while w.time_s() + 0.5 * w.params().dt < end {
        w.step();
        k += 1;
        let now = in_hand(&w);
        c.origin_m = c.origin_m.max((now.translation.vector - grasped.translation.vector).norm());
        let tip = now * funnel::t_funnel_tip();
        c.tip_m = c.tip_m.max((tip.translation.vector - tip0.translation.vector).norm());
        c.rotation_rad = c.rotation_rad.max(now.rotation.angle_to(&grasped.rotation));
        for contact in w.contacts_now() {
            let pad = |i: usize| matches!(w.owners()[i].kind, OwnerKind::Robot { pad: true, .. });
            let robot = |i: usize| matches!(w.owners()[i].kind, OwnerKind::Robot { .. });
            let with_funnel = contact.a == funnel_idx || contact.b == funnel_idx;
            let grip = with_funnel && (pad(contact.a) || pad(contact.b));
            if !grip && (with_funnel || robot(contact.a) || robot(contact.b)) {
                c.other_force_n = c.other_force_n.max(contact.force_n);
            }
        }
        if k.is_multiple_of(10) {
            samples.push(w.link_pose(names::TCP).unwrap().translation.vector);
        }
    }
    for s in samples.windows(3) {
        c.tcp_speed_mps = c.tcp_speed_mps.max((s[2] - s[1]).norm() / 0.01);
        c.tcp_accel_mps2 = c.tcp_accel_mps2.max((s[2] - 2.0 * s[1] + s[0]).norm() / 1e-4);
    }
    let tcp_end = w.link_pose(names::TCP).unwrap();
    c.distance_m = (tcp_end.translation.vector - tcp_start.translation.vector).norm();
    c.turn_rad = tcp_end.rotation.angle_to(&tcp_start.rotation);
    c
}

#[test]
fn the_held_funnel_stays_in_the_hand_while_carried_to_the_port() {
    // At 1 substep x 8 or x 12 PGS sweeps the funnel slides 70 / 64 mm (tip) out of the hand here, as in the
    // oracle insertion trials (0/20 and 3/20 there), where every other physics test passes; it slides as far
    // when the arm holds still at the parked start for as long, so what fails there is holding the funnel
    // in that hand orientation at all. At 1 x 16 and 2 x 8 the tip moves 0.37 / 0.36 mm over the carry
    // (0.01 mm held still).
    let c = carry(PhysicsParams::default());
    eprintln!("carry: {c:?}");
    // The carry is the trials' kind: most of a metre over seconds, tens of degrees of turn, ~0.5 m/s peak.
    assert!(c.distance_m > 0.5 && c.turn_rad > 0.5 && c.tcp_speed_mps > 0.4 && c.duration_s > 2.0, "{c:?}");
    assert!(c.tip_m < MAX_CARRY_SLIP_M, "tip moved {:.3} mm in the hand: {c:?}", c.tip_m * 1e3);
    assert!(c.origin_m < MAX_CARRY_SLIP_M, "collar moved {:.3} mm in the hand: {c:?}", c.origin_m * 1e3);
    assert!(c.other_force_n < 1.0, "the funnel or the robot touched something: {c:?}");
    clean_grasp(&c.settle).unwrap();
}
