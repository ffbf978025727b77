//! Validator: valid trajectories pass; each injected fault is caught and named.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};

use super::*;
use crate::arm::Q_READY;
use crate::ik::{IkParams, IkSolver};
use crate::trajectory::{io, time_parametrise, JointSpline, JointTrajectory, MotionLimits};

fn validator() -> Validator {
    let scene = scenes::builtin("oil_change").unwrap().instantiate(1).unwrap();
    Validator::for_scene(&scene).unwrap()
}

fn q_start() -> Vec<f64> {
    vec![0.0, -0.6, 0.0, -1.9, 0.0, 1.0, 0.0]
}

fn joint_move(v: &Validator, waypoints: Vec<Vec<f64>>) -> JointTrajectory {
    let chain = &v.arm().chain_tcp;
    time_parametrise(&JointSpline::new(waypoints), &MotionLimits::planning(chain), 0.01, &chain.joint_names())
}

fn base(v: &Validator) -> JointTrajectory {
    joint_move(v, vec![q_start(), Q_READY.to_vec()])
}

fn kinds(r: &ValidationReport) -> Vec<ViolationKind> {
    r.violations.iter().map(|v| v.kind).collect()
}

#[test]
fn valid_trajectories_pass_in_json_and_csv() {
    let mut v = validator();
    let t = base(&v);
    let r = v.validate(&t);
    assert!(r.passed(), "{r}");
    assert!(r.summary.max_velocity_ratio > 0.1 && r.summary.max_velocity_ratio < 1.0);
    assert!(v.validate(&io::from_json_str(&io::to_json_string(&t), "t.json").unwrap()).passed());
    assert!(v.validate(&io::from_csv_str(&io::to_csv_string(&t), "t.csv").unwrap()).passed());
    // Columns in another order are matched by name.
    let mut shuffled = t.clone();
    shuffled.joint_names.reverse();
    for p in &mut shuffled.points {
        p.positions.reverse();
        if let Some(vel) = &mut p.velocities {
            vel.reverse();
        }
    }
    assert!(v.validate(&shuffled).passed());
    // A longer, slower trajectory through a second posture.
    let t2 = joint_move(&v, vec![Q_READY.to_vec(), vec![0.4, 0.8, 0.2, -1.2, 0.1, 1.0, 0.5]]);
    assert!(v.validate(&t2).passed());
}

fn caught(v: &mut Validator, t: &JointTrajectory, kind: ViolationKind) -> ValidationReport {
    let r = v.validate(t);
    assert!(kinds(&r).contains(&kind), "expected {kind:?}, got:\n{r}");
    r
}

#[test]
fn injected_faults_are_caught_and_named() {
    let mut v = validator();
    let good = base(&v);
    let mid = good.points.len() / 2;
    let mut count = 0;

    // 1. Position limit overshoot on joint 2.
    let mut t = good.clone();
    for p in &mut t.points[mid..mid + 5] {
        p.positions[1] = 2.2;
    }
    let r = caught(&mut v, &t, ViolationKind::PositionLimit);
    let pl = r.of_kind(ViolationKind::PositionLimit).next().unwrap();
    assert_eq!(pl.subject, "iiwa_joint_2");
    assert!((pl.amount - (2.2 - 120f64.to_radians())).abs() < 1e-3, "{pl}");
    count += 1;

    // 2. Speed spike: one sample displaced by 0.1 rad.
    let mut t = good.clone();
    t.points[mid].positions[3] += 0.1;
    let r = caught(&mut v, &t, ViolationKind::VelocityLimit);
    assert!(r.of_kind(ViolationKind::VelocityLimit).any(|x| x.subject == "iiwa_joint_4"));
    count += 1;

    // 3. Too fast overall: timestamps compressed 5x (velocities scaled to match).
    let mut t = good.clone();
    for p in &mut t.points {
        p.time_s *= 0.2;
        if let Some(vel) = &mut p.velocities {
            vel.iter_mut().for_each(|x| *x *= 5.0);
        }
    }
    caught(&mut v, &t, ViolationKind::VelocityLimit);
    count += 1;

    // 4. Acceleration: time compressed 1.6x (velocity still within limits, acceleration x2.56).
    let mut t = good.clone();
    let limits = v.config().limits.clone();
    v.config_mut().limits.acceleration = vec![1.0; 7];
    for p in &mut t.points {
        p.time_s /= 1.6;
        if let Some(vel) = &mut p.velocities {
            vel.iter_mut().for_each(|x| *x *= 1.6);
        }
    }
    caught(&mut v, &t, ViolationKind::AccelerationLimit);
    v.config_mut().limits = limits;
    count += 1;

    // 5. Jerk: a 0.1 mrad bump (velocity and acceleration stay small).
    let mut t = good.clone();
    t.points[mid].positions[0] += 1e-4;
    let r = caught(&mut v, &t, ViolationKind::JerkLimit);
    assert!(!kinds(&r).contains(&ViolationKind::VelocityLimit));
    count += 1;

    // 6. Non-monotonic time.
    let mut t = good.clone();
    t.points[mid].time_s = t.points[mid - 2].time_s;
    caught(&mut v, &t, ViolationKind::NonMonotonicTime);
    count += 1;

    // 7. Collision through the table: the TCP driven 5 cm into the table top.
    let chain = v.arm().chain_tcp.clone();
    let mut ik = IkSolver::new(chain.clone(), IkParams::default());
    let down = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI);
    let into_table =
        v.arm().t_world_base.inverse() * Isometry3::from_parts(Vector3::new(0.55, 0.25, 0.67).into(), down);
    let q_table = ik.solve(&into_table, &Q_READY).unwrap().q;
    let t = joint_move(&v, vec![Q_READY.to_vec(), q_table]);
    let r = caught(&mut v, &t, ViolationKind::EnvironmentCollision);
    assert!(r.of_kind(ViolationKind::EnvironmentCollision).any(|x| x.subject.ends_with("/ table")), "{r}");
    count += 1;

    // 8. Self-collision: a posture folding the arm onto itself (first found among seeded random postures).
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let folded = (0..500)
        .map(|_| {
            chain.joints.iter().map(|j| rng.random_range(0.9 * j.lower..=0.9 * j.upper)).collect::<Vec<f64>>()
        })
        .find(|q| {
            let r = v.validate(&joint_move(&v, vec![q.clone(), q.clone()]));
            kinds(&r).contains(&ViolationKind::SelfCollision)
        })
        .expect("a self-colliding posture");
    let t = joint_move(&v, vec![Q_READY.to_vec(), folded]);
    caught(&mut v, &t, ViolationKind::SelfCollision);
    count += 1;

    // 9. Unknown joint name.
    let mut t = good.clone();
    t.joint_names[2] = "iiwa_joint_33".into();
    let r = caught(&mut v, &t, ViolationKind::UnknownJoint);
    assert!(r.violations.iter().any(|x| x.subject == "iiwa_joint_33"));
    assert!(kinds(&r).contains(&ViolationKind::MissingJoint));
    count += 1;

    // 10. Missing joint (six columns).
    let mut t = good.clone();
    t.joint_names.pop();
    for p in &mut t.points {
        p.positions.pop();
        p.velocities = None;
    }
    let r = caught(&mut v, &t, ViolationKind::MissingJoint);
    assert!(r.violations.iter().any(|x| x.subject == "iiwa_joint_7"));
    count += 1;

    // 11. Velocities that do not match the positions (e.g. written in deg/s).
    let mut t = good.clone();
    for p in &mut t.points {
        if let Some(vel) = &mut p.velocities {
            vel.iter_mut().for_each(|x| *x = x.to_degrees());
        }
    }
    caught(&mut v, &t, ViolationKind::VelocityMismatch);
    count += 1;

    // 12. Through a singularity: the arm straight up (q = 0).
    let t = joint_move(&v, vec![Q_READY.to_vec(), vec![0.0; 7]]);
    caught(&mut v, &t, ViolationKind::Singularity);
    count += 1;

    // 13. Gravity torque: a 60 kg payload in the hand at the ready posture.
    v.config_mut().payload_kg = 60.0;
    caught(&mut v, &good, ViolationKind::GravityTorque);
    v.config_mut().payload_kg = 0.0;
    count += 1;

    assert!(count >= 10);
    assert!(v.validate(&good).passed());
}

#[test]
fn gravity_torque_vanishes_upright_and_grows_with_the_lever() {
    // Straight up, no torque from gravity on any joint; tilting J2 by 90° puts the whole arm's moment on it.
    let v = validator();
    let up = v.gravity_torque(&[0.0; 7]);
    assert!(up.iter().all(|t| t.abs() < 1e-9), "{up:?}");
    let tilted = v.gravity_torque(&[0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(tilted[1].abs() > 50.0, "{tilted:?}");
    assert!(tilted[1].abs() > tilted[3].abs() && tilted[3].abs() > tilted[5].abs());
}

#[test]
fn svg_plot_is_written() {
    let mut v = validator();
    let t = base(&v);
    let report = v.validate(&t);
    let dir = std::env::temp_dir().join(format!("planning-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("traj.svg");
    let chain = &v.arm().chain_tcp;
    let limits = PlotLimits { lower: chain.lower(), upper: chain.upper(), velocity: chain.velocity_limits() };
    write_svg(&path, &t, &limits, Some(&report)).unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("iiwa_joint_7 velocity") && svg.contains("polyline"));
    std::fs::remove_dir_all(&dir).unwrap();
}
