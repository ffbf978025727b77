//! Sleeping fingers: while the gripper is open, idle and untouched its fingers are welded into the hand, and
//! that changes the motion by no more than solver noise; a Close command or a touch rebuilds them, and a
//! snapshot taken while they sleep replays bit for bit.

mod physics_support;

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use physics_support::*;
use robots::models::names;
use scenes::objects::ObjectKind;
use sim::physics::setup::object_of_kind;
use sim::physics::{GripperAction, PhysicsParams, PhysicsWorld};

fn params(finger_sleep: bool) -> PhysicsParams {
    PhysicsParams { finger_sleep, ..PhysicsParams::default() }
}

/// A move to 12 cm above the cap at 0.3 m/s, a pause, then (if `close`) a Close.
fn approach(w: &mut PhysicsWorld, close: bool) -> f64 {
    let p = (t_world_port() * scenes::objects::cap::t_cap_grasp()).translation.vector;
    let mut plan = CartesianPlan::new(Q_READY);
    plan.move_to(top_down(p + Vector3::new(0.0, 0.0, 0.12)), 0.3).wait(0.1);
    if close {
        plan.gripper(GripperAction::Close).wait(2.0);
    }
    let plan = plan.build();
    let end = plan.end_time();
    w.set_plan(plan).unwrap();
    end
}

/// Per step: flange position (m), both pads' positions (m) and the gripper opening (m).
fn trace(finger_sleep: bool, close: bool) -> (Vec<[Vector3<f64>; 3]>, Vec<f64>, Vec<bool>) {
    let mut w = task_world_with(true, vec![], &Q_READY, params(finger_sleep));
    let end = approach(&mut w, close);
    let (mut poses, mut openings, mut asleep) = (Vec::new(), Vec::new(), Vec::new());
    while w.time_s() < end {
        w.step();
        let at = |link: &str| w.link_pose(link).unwrap().translation.vector;
        poses.push([at(names::FLANGE), at(names::LEFT_PAD), at(names::RIGHT_PAD)]);
        openings.push(w.gripper_opening_m().unwrap());
        asleep.push(w.fingers_asleep());
    }
    (poses, openings, asleep)
}

#[test]
fn welded_fingers_move_the_arm_and_pads_as_free_ones_do() {
    let (welded, open_w, asleep) = trace(true, false);
    let (free, open_f, never) = trace(false, false);
    assert!(never.iter().all(|a| !a), "finger_sleep = false must never weld");
    let slept = asleep.iter().filter(|a| **a).count();
    assert!(slept as f64 > 0.9 * asleep.len() as f64, "asleep only {slept} of {} steps", asleep.len());
    let mut worst: f64 = 0.0;
    for (a, b) in welded.iter().zip(&free) {
        for k in 0..3 {
            worst = worst.max((a[k] - b[k]).norm());
        }
    }
    let opening = open_w.iter().zip(&open_f).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    eprintln!(
        "{} steps, asleep {slept}: flange/pads differ <= {:.3} um, opening <= {:.3} um",
        welded.len(),
        worst * 1e6,
        opening * 1e6
    );
    assert!(worst < 1e-5, "welding the fingers moved the flange or a pad {:.3} um", worst * 1e6);
    assert!(opening < 1e-5, "welding the fingers changed the opening {:.3} um", opening * 1e6);
}

#[test]
fn a_close_command_rebuilds_the_fingers_and_they_close_as_free_ones_do() {
    let (welded, open_w, asleep) = trace(true, true);
    let (free, open_f, _) = trace(false, true);
    assert!(asleep.iter().any(|a| *a), "the fingers never slept before the close");
    assert!(!asleep.last().unwrap(), "the fingers are still welded after the close");
    assert!(*open_w.last().unwrap() < 1e-3, "the gripper did not close: {} m", open_w.last().unwrap());
    let mut worst: f64 = 0.0;
    for (a, b) in welded.iter().zip(&free) {
        for k in 0..3 {
            worst = worst.max((a[k] - b[k]).norm());
        }
    }
    let opening = open_w.iter().zip(&open_f).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    eprintln!("flange/pads differ <= {:.3} um, opening <= {:.3} um", worst * 1e6, opening * 1e6);
    assert!(worst < 2e-5, "flange or pad {:.3} um apart", worst * 1e6);
    assert!(opening < 2e-5, "opening {:.3} um apart", opening * 1e6);
}

#[test]
fn a_touch_wakes_the_fingers() {
    let cube = object_of_kind(
        "cube",
        &ObjectKind::Box { size: [0.02, 0.02, 0.02] },
        Isometry3::from_parts(nalgebra::Translation3::new(0.9, -0.4, 0.73), UnitQuaternion::identity()),
    );
    let mut w = task_world_with(true, vec![cube], &Q_READY, params(true));
    approach(&mut w, false);
    w.run_for(0.2);
    assert!(w.fingers_asleep(), "the open, idle fingers did not sleep");
    // The cube put against the outside of the left pad: the welded pad touches it, the fingers wake.
    let pad = w.link_pose(names::LEFT_PAD).unwrap();
    let right = w.link_pose(names::RIGHT_PAD).unwrap().translation.vector;
    let out = (pad.translation.vector - right).normalize();
    let at = Isometry3::from_parts((pad.translation.vector + out * 0.008).into(), pad.rotation);
    w.set_object_pose("cube", &at).unwrap();
    for _ in 0..3 {
        w.step();
    }
    assert!(!w.fingers_asleep(), "a finger touched the cube and stayed welded");
}

#[test]
fn a_snapshot_taken_while_the_fingers_sleep_replays_bit_for_bit() {
    let mut w = task_world_with(true, vec![], &Q_READY, params(true));
    approach(&mut w, true);
    w.run_for(0.3);
    assert!(w.fingers_asleep());
    let snap = w.snapshot();
    // The move takes 3.2 s; the close comes 0.1 s after it.
    w.run_for(3.5);
    assert!(!w.fingers_asleep(), "the close did not wake the fingers");
    let first = (w.state_bits(), w.gripper_opening_m());
    w.restore(&snap);
    assert!(w.fingers_asleep(), "the restore did not bring the welded fingers back");
    w.run_for(3.5);
    assert_eq!((w.state_bits(), w.gripper_opening_m()), first, "restored run diverged");
}
