//! The physics benchmark in MuJoCo: the same scene, step, settle and arm sway as
//! [`crate::physics::bench::measure`], timed the same way, reported in the same
//! [`PhysicsBenchReport`].

use std::time::Instant;

use super::error::MujocoError;
use super::world::MujocoWorld;
use crate::physics::bench::PhysicsBenchReport;
use crate::physics::plan::{ControlPlan, JointKnot, JointPath};
use crate::physics::{PhysicsParams, WorldSpec};

/// Engine label of the reports.
pub const ENGINE: &str = "mujoco 3.17.0";

/// The rapier benchmark's sway: every arm joint ±0.1 rad around its current position, 4 s period, knots
/// every 50 ms, for `duration_s`.
fn sway_plan(world: &MujocoWorld, duration_s: f64) -> ControlPlan {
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

/// Times `repeats` runs of `steps` steps of `spec` in MuJoCo, each from a freshly built world after a
/// [`crate::physics::bench::SETTLE_S`] settle with the sway installed (model compilation and settling are not timed), and reports the median.
pub fn measure(
    spec: &WorldSpec,
    params: &PhysicsParams,
    steps: u64,
    repeats: usize,
) -> Result<PhysicsBenchReport, MujocoError> {
    let mut times = Vec::with_capacity(repeats.max(1));
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let mut world = MujocoWorld::new(spec, params.clone())?;
        world.run_for(crate::physics::bench::SETTLE_S);
        let plan = sway_plan(&world, steps as f64 * params.dt + 1.0);
        world.set_plan(plan)?;
        let t0 = Instant::now();
        for _ in 0..steps {
            world.step();
        }
        times.push(t0.elapsed().as_secs_f64());
        last = Some(world);
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let median = times[times.len() / 2];
    let per_step = median / steps.max(1) as f64;
    let (contact_pairs, bodies) = last
        .as_ref()
        .map_or((0, 0), |w| (w.contacts_now().len(), spec.robot.bodies.len() + spec.objects.len()));
    Ok(PhysicsBenchReport {
        engine: ENGINE.into(),
        steps,
        dt_s: params.dt,
        us_per_step: per_step * 1e6,
        steps_per_s: 1.0 / per_step,
        realtime_factor: params.dt / per_step,
        contact_pairs,
        bodies,
        // MuJoCo steps every body every step.
        awake_objects: spec.objects.iter().filter(|o| !o.is_static).count(),
        // MuJoCo keeps every joint.
        fingers_asleep: false,
    })
}
