//! The physics benchmark scene and its measurement, shared by `cargo bench -p sim --bench physics` and
//! `dsr bench physics`: the full arm + gripper + engine scene of a scene file at 1 kHz, the arm swaying
//! through a slow joint-space motion so the multibody and its contacts stay active.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::error::PhysicsError;
use super::plan::{ControlPlan, JointKnot, JointPath};
use super::world::PhysicsWorld;

/// Result of a benchmark run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhysicsBenchReport {
    /// Engine label.
    pub engine: String,
    /// Steps timed.
    pub steps: u64,
    /// Step (s).
    pub dt_s: f64,
    /// Median wall time per step over the repeats (µs).
    pub us_per_step: f64,
    /// Steps per wall second.
    pub steps_per_s: f64,
    /// Simulated seconds per wall second (real-time factor).
    pub realtime_factor: f64,
    /// Active contact pairs at the end.
    pub contact_pairs: usize,
    /// Bodies in the world (robot bodies and objects).
    pub bodies: usize,
    /// Objects awake at the end (the others rest asleep on the table; see `PhysicsParams::sleeping`).
    pub awake_objects: usize,
    /// The gripper's fingers were welded into the hand at the end (see `PhysicsParams::finger_sleep`; the
    /// scene's gripper is open and idle, so they sleep unless that is off).
    #[serde(default)]
    pub fingers_asleep: bool,
}

/// A slow sway of every arm joint (±0.1 rad around the current targets, 4 s period) for `duration_s`.
pub fn sway_plan(world: &PhysicsWorld, duration_s: f64) -> ControlPlan {
    let names = world.arm_joint_names();
    let q0 = world.arm_positions();
    let n = (duration_s / 0.05).ceil() as usize;
    let w = 2.0 * std::f64::consts::PI / 4.0;
    let knots = (0..=n)
        .map(|k| {
            let t = k as f64 * 0.05;
            JointKnot {
                time_s: t,
                positions: q0.iter().map(|q| q + 0.1 * (w * t).sin()).collect(),
                velocities: q0.iter().map(|_| 0.1 * w * (w * t).cos()).collect(),
            }
        })
        .collect();
    ControlPlan { arm: JointPath { joint_names: names, knots }, gripper: Vec::new() }
}

/// Settling time before the timed runs (s): the objects come to rest on the table (and fall asleep when
/// sleeping is on) while the arm holds still.
pub const SETTLE_S: f64 = 1.0;

/// Times `repeats` runs of `steps` steps from the same snapshot of `world` (after a [`SETTLE_S`] settle) and
/// reports the median.
pub fn measure(
    world: &mut PhysicsWorld,
    steps: u64,
    repeats: usize,
) -> Result<PhysicsBenchReport, PhysicsError> {
    world.run_for(SETTLE_S);
    let plan = sway_plan(world, steps as f64 * world.params().dt + 1.0);
    world.set_plan(plan)?;
    let snap = world.snapshot();
    let mut times = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        world.restore(&snap);
        let t0 = Instant::now();
        for _ in 0..steps {
            world.step();
        }
        times.push(t0.elapsed().as_secs_f64());
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let median = times[times.len() / 2];
    let per_step = median / steps as f64;
    Ok(PhysicsBenchReport {
        engine: "rapier3d-f64 0.36".into(),
        steps,
        dt_s: world.params().dt,
        us_per_step: per_step * 1e6,
        steps_per_s: 1.0 / per_step,
        realtime_factor: world.params().dt / per_step,
        contact_pairs: world.contacts_now().len(),
        bodies: world.robot().bodies.len() + world.objects().len(),
        awake_objects: world.awake_objects(),
        fingers_asleep: world.fingers_asleep(),
    })
}
