//! Physical trials: plan from an *estimated* pose, execute in the rapier world, score from the physics state.
//!
//! The planner sees only the estimate; the physics world is built from the scene instance's truth, so an
//! estimation error becomes a physical miss, exactly as on the real robot.

use std::time::Instant;

use anyhow::Context;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use planning::arm::Arm;
use planning::collision::{world_from_scene, ObstacleModel};
use planning::tasks::{
    plan_cap_grasp, plan_funnel_insertion, CapGraspParams, GripperCommand, InsertionParams, PlannerSettings,
    TaskPlan,
};
use rand::Rng;
use robots::models::{names, system, GRIPPER_MAX_OPENING_M};
use scenes::objects::{engine, funnel};
use scenes::{ObjectClass, SceneInstance};
use serde::{Deserialize, Serialize};
use sim::physics::grasp::{run_grasp_settle, GraspSettle};
use sim::physics::setup::{hand_clearance, open_pads_around, HandClearance};
use sim::physics::{
    ControlPlan, GripperAction, GripperEvent, JointKnot, JointPath, PhysicsParams, PhysicsWorld,
};
use sim::scoring::funnel_insertion::INSERTION_TRAVEL_M;
use sim::scoring::{score_cap_grasp, score_funnel_insertion, TrialMonitor};

use super::capture::ARM_Q_PARKED;

/// The outcome of one physical cap-grasp trial.
#[derive(Clone, Debug, Serialize)]
pub struct CapGraspTrial {
    /// Which estimate the plan used (method name, or "truth (oracle)").
    pub pose_source: String,
    /// Planned at all? (`false`: the planner found no collision-free plan for the estimate.)
    pub planned: bool,
    /// Success from the physics state (cap ≥ 30 mm above its seat, held between the pads).
    pub success: bool,
    /// Named failure mode, or the planning error.
    pub failure: Option<String>,
    /// Cap lift above its seat at the end, mm.
    pub lift_mm: f64,
    /// Simulated seconds.
    pub sim_s: f64,
    /// Wall time of planning + physics, s.
    pub wall_s: f64,
}

/// Converts a planning task plan into the physics controller's input.
pub fn control_plan(plan: &TaskPlan) -> ControlPlan {
    let traj = &plan.trajectory;
    let knots = traj
        .points
        .iter()
        .map(|p| JointKnot {
            time_s: p.time_s,
            positions: p.positions.clone(),
            velocities: p.velocities.clone().unwrap_or_else(|| vec![0.0; p.positions.len()]),
        })
        .collect();
    let gripper = plan
        .gripper_events
        .iter()
        .map(|e| GripperEvent {
            time_s: e.time_s,
            action: match e.command {
                GripperCommand::Open => GripperAction::Open,
                GripperCommand::Close => GripperAction::Close,
            },
        })
        .collect();
    ControlPlan { arm: JointPath { joint_names: traj.joint_names.clone(), knots }, gripper }
}

/// Plans a cap grasp from `t_world_engine_estimate` and runs it in physics on the true scene.
pub fn cap_grasp_trial(
    inst: &SceneInstance,
    t_world_engine_estimate: &Isometry3<f64>,
    pose_source: &str,
) -> anyhow::Result<CapGraspTrial> {
    Ok(cap_grasp_trial_detailed(inst, t_world_engine_estimate, pose_source)?.trial)
}

/// A cap-grasp trial with the contact and engine numbers of the physics run.
#[derive(Clone, Debug, Serialize)]
pub struct CapGraspDetail {
    /// The trial's outcome.
    pub trial: CapGraspTrial,
    /// Largest contact force on the robot or the cap, grip contacts excluded (N).
    pub peak_contact_force_n: f64,
    /// Largest finger–engine contact force (N): the gripper on the port assembly.
    pub peak_finger_engine_force_n: f64,
    /// Engine translation over the trial (mm).
    pub engine_shift_mm: f64,
    /// Engine rotation over the trial (deg).
    pub engine_rotation_deg: f64,
}

/// [`cap_grasp_trial`] with the contact forces and the engine's motion.
pub fn cap_grasp_trial_detailed(
    inst: &SceneInstance,
    t_world_engine_estimate: &Isometry3<f64>,
    pose_source: &str,
) -> anyhow::Result<CapGraspDetail> {
    cap_grasp_trial_with(inst, t_world_engine_estimate, pose_source, &PhysicsParams::default())
}

/// [`cap_grasp_trial_detailed`] in a physics world with `params`.
pub fn cap_grasp_trial_with(
    inst: &SceneInstance,
    t_world_engine_estimate: &Isometry3<f64>,
    pose_source: &str,
    params: &PhysicsParams,
) -> anyhow::Result<CapGraspDetail> {
    let t0 = Instant::now();
    let r = &inst.robot;
    let q_start = r.arm_q.unwrap_or(ARM_Q_PARKED);
    let arm = Arm::iiwa(r.t_world_base, [r.head_pan, r.head_tilt], GRIPPER_MAX_OPENING_M)?;
    let obstacles =
        world_from_scene(arm.collision.clone(), arm.t_world_base, inst, ObstacleModel::ExactEngine, &[])?;
    let settings = PlannerSettings::for_arm(&arm);
    let plan = plan_cap_grasp(
        &arm,
        &obstacles,
        "engine",
        "cap",
        t_world_engine_estimate,
        &q_start,
        &settings,
        &CapGraspParams::default(),
    );
    let plan = match plan {
        Ok(p) => p,
        Err(e) => {
            return Ok(CapGraspDetail {
                trial: CapGraspTrial {
                    pose_source: pose_source.into(),
                    planned: false,
                    success: false,
                    failure: Some(format!("planning: {e}")),
                    lift_mm: 0.0,
                    sim_s: 0.0,
                    wall_s: t0.elapsed().as_secs_f64(),
                },
                peak_contact_force_n: 0.0,
                peak_finger_engine_force_n: 0.0,
                engine_shift_mm: 0.0,
                engine_rotation_deg: 0.0,
            })
        }
    };
    let sys = system();
    let spec = sim::physics::setup::world_from_scene(&sys, inst, &ARM_Q_PARKED)
        .context("building the physics world")?;
    let mut world = PhysicsWorld::new(&spec, params.clone()).context("creating the physics world")?;
    world.set_plan(control_plan(&plan.plan)).context("loading the plan")?;
    let mut monitor = TrialMonitor::new(&world, "cap", "engine")?;
    monitor.run_plan(&mut world, 0.5, None);
    let cap = inst.object("cap").context("the scene has no cap")?;
    let score = score_cap_grasp(&world, &monitor, &cap.t_world_object)?;
    let (shift, rot) = monitor.engine_motion(&world)?;
    Ok(CapGraspDetail {
        trial: CapGraspTrial {
            pose_source: pose_source.into(),
            planned: true,
            success: score.success,
            failure: score.failure.map(|f| format!("{f:?}")),
            lift_mm: score.lift_m * 1e3,
            sim_s: world.time_s(),
            wall_s: t0.elapsed().as_secs_f64(),
        },
        peak_contact_force_n: monitor.peak_contact_n,
        peak_finger_engine_force_n: monitor.peak_finger_engine_n,
        engine_shift_mm: shift * 1e3,
        engine_rotation_deg: rot.to_degrees(),
    })
}

/// `t_world_engine` displaced by `offset_m` (world frame, m) and turned by `yaw_rad` about the world z axis
/// through the engine frame's origin: the "estimate" of an offset trial.
pub fn offset_pose(t_world_engine: &Isometry3<f64>, offset_m: &Vector3<f64>, yaw_rad: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(t_world_engine.translation.vector + offset_m),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_rad) * t_world_engine.rotation,
    )
}

/// A random engine placement within the arm's reach on the table, in the robot base's frame: x 0.60..0.80 m
/// forward, y −0.15..0.15 m, yaw −0.6..0.6 rad, at the scene engine's height.
pub fn random_engine_pose(base: &SceneInstance, rng: &mut impl Rng) -> anyhow::Result<Isometry3<f64>> {
    let e = base.first_of_class(ObjectClass::Engine).context("the scene has no engine")?.t_world_object;
    let t_world_base = base.robot.t_world_base;
    let p_base = Vector3::new(rng.random_range(0.60..0.80), rng.random_range(-0.15..0.15), 0.0);
    let yaw = rng.random_range(-0.6..0.6);
    let mut p = t_world_base * nalgebra::Point3::from(p_base);
    p.z = e.translation.z;
    let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw + t_world_base.rotation.euler_angles().2);
    Ok(Isometry3::from_parts(Translation3::from(p.coords), r))
}

/// Trial `seed`'s instance with the engine at a seeded random pose within reach: `scene` instantiated with
/// `seed`, the engine moved to [`random_engine_pose`] drawn from a ChaCha8 stream seeded with `seed`, and
/// reduced to the task objects ([`moved_engine_scene`]). `dsr trial --placement random` and the oracle
/// tests use this.
pub fn random_placement_instance(scene: &scenes::Scene, seed: u64) -> anyhow::Result<SceneInstance> {
    use rand::SeedableRng;
    let inst =
        scene.instantiate(seed).with_context(|| format!("instantiating {} (seed {seed})", scene.name))?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let t = random_engine_pose(&inst, &mut rng)?;
    Ok(moved_engine_scene(&inst, &t))
}

/// The task-only scene of a randomised trial: the table(s), the engine moved to `t_world_engine` with its cap
/// seated, and the funnel; the other objects (bottle, clutter) are removed so the new placement cannot
/// overlap them.
pub fn moved_engine_scene(base: &SceneInstance, t_world_engine: &Isometry3<f64>) -> SceneInstance {
    let mut s = base.clone();
    s.objects.retain(|o| {
        matches!(o.class, ObjectClass::Engine | ObjectClass::Cap | ObjectClass::Funnel) || o.is_static
    });
    for o in &mut s.objects {
        match o.class {
            ObjectClass::Engine => o.t_world_object = *t_world_engine,
            ObjectClass::Cap => o.t_world_object = t_world_engine * scenes::objects::t_engine_cap_seated(),
            _ => {}
        }
    }
    s
}

/// The outcome of one physical funnel-insertion trial (all numbers from the physics state of the true scene).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FunnelInsertionTrial {
    /// Which estimate the plan used (method name, or "truth (oracle)").
    pub pose_source: String,
    /// Planned at all? (`false`: the planner found no collision-free plan for the estimate.)
    pub planned: bool,
    /// Success from the physics state: tip ≥ 21 mm below the rim and inside the bore, engine moved < 2 mm and
    /// < 1°.
    pub success: bool,
    /// Named failure mode (`rim_collision`, `engine_pushed`, `slipped_in_hand`, `missed`), or the planning
    /// error.
    pub failure: Option<String>,
    /// Depth of the funnel tip below the true port rim at the end, along the port axis (mm, positive inside).
    pub tip_depth_mm: f64,
    /// Distance of the tip centre from the true port axis at the end (mm).
    pub tip_radial_mm: f64,
    /// Engine translation over the trial (mm).
    pub engine_shift_mm: f64,
    /// Engine rotation over the trial (deg).
    pub engine_rotation_deg: f64,
    /// Largest contact force on the robot or the funnel, grip contacts excluded (N), from the plan's start
    /// (after the grasp) to the end: the funnel on the rim or the bore wall, the robot touching anything.
    /// 0 when nothing but the pads touches them: a clean insertion, as from the true pose, clears the bore
    /// (tip 8 mm outer radius, bore 11.5 mm) and records 0.
    pub peak_contact_force_n: f64,
    /// Largest funnel–engine contact force (N).
    pub peak_funnel_engine_force_n: f64,
    /// How far the funnel moved in the hand between the grasp and the end (mm).
    pub slip_in_hand_mm: f64,
    /// What the gripper's closing on the funnel did before the plan started (contact forces, penetration,
    /// pad opening, the funnel's drop); `None` when nothing was planned (and in records written before it).
    #[serde(default)]
    pub grasp: Option<GraspSettle>,
    /// How far the funnel started from the pads and from the rest of the robot (m); `None` when nothing was
    /// planned (and in records written before it).
    #[serde(default)]
    pub hand_clearance: Option<HandClearance>,
    /// Simulated seconds.
    pub sim_s: f64,
    /// Wall time of planning + physics, s.
    pub wall_s: f64,
}

/// Angle between the held funnel's axis and the approach axis (TCP z) in insertion trials (rad): 80°. The
/// planner's default 45° puts the funnel's bowl through the gripper body (the palm and the finger links), so
/// the pads cannot hold it where it is planned; below about 70° the bowl still touches the palm and the
/// funnel pivots between the pads; larger angles bring the palm down towards the engine.
pub const FUNNEL_HOLD_PHI_RAD: f64 = 80.0 * std::f64::consts::PI / 180.0;

/// The insertion planner's parameters in physics trials: the funnel held at [`FUNNEL_HOLD_PHI_RAD`], the tip
/// aimed [`INSERTION_OVERTRAVEL_M`] past the scored depth, the rest default.
pub fn funnel_insertion_params() -> InsertionParams {
    InsertionParams {
        t_tcp_funnel: planning::tasks::t_tcp_funnel(FUNNEL_HOLD_PHI_RAD),
        insertion_depth_m: INSERTION_TRAVEL_M + INSERTION_OVERTRAVEL_M,
        ..InsertionParams::default()
    }
}

/// The fallback hold angle of [`funnel_insertion_attempts`] (rad): 75°.
pub const FUNNEL_HOLD_PHI_FALLBACK_RAD: f64 = 75.0 * std::f64::consts::PI / 180.0;

/// The planner's attempts in physics trials, tried in order until one plans: [`funnel_insertion_params`]
/// (24 rotations about the port axis, tip 100 mm above the rim on approach), then 72 rotations with the
/// approach point at 100, 70 and 140 mm, then the funnel held at [`FUNNEL_HOLD_PHI_FALLBACK_RAD`]. The
/// physics world puts the funnel in the hand with the in-hand pose of the attempt that planned; what changes
/// first is where the hand is allowed to come from. Placements near the edge of
/// the reach or under the head's camera leave few rotations whose approach clears the robot's own body and
/// the planner's 7 mm margin, and the first set alone misses those.
pub fn funnel_insertion_attempts() -> Vec<InsertionParams> {
    let base = funnel_insertion_params();
    let mut out = vec![base.clone()];
    for height in [0.10, 0.07, 0.14] {
        out.push(InsertionParams { yaw_candidates: 72, approach_height_m: height, ..base.clone() });
    }
    // Last, the hand tilted 5° further up (funnel at 75° to the approach): the palm clears the engine by a
    // few more millimetres, still above the ~70° where the bowl meets the palm.
    out.push(InsertionParams {
        t_tcp_funnel: planning::tasks::t_tcp_funnel(FUNNEL_HOLD_PHI_FALLBACK_RAD),
        yaw_candidates: 72,
        ..base
    });
    out
}

/// How far past the scored 21 mm the planner aims the tip (m): the servo's sag under the funnel's weight and
/// the contact compliance leave the tip a fraction of a millimetre short of the planned depth, and aiming at
/// the threshold itself would score a clean insertion as a miss.
pub const INSERTION_OVERTRAVEL_M: f64 = 0.002;

/// Gap between each pad and the funnel's collar when an insertion trial starts (m).
pub const FUNNEL_PAD_GAP_M: f64 = 0.0002;

/// Time the gripper gets to close on the funnel's collar before the insertion plan starts (s).
pub const FUNNEL_GRASP_SETTLE_S: f64 = 0.3;

/// Plans a funnel insertion from `t_world_engine_estimate` and runs it in physics on the true scene.
///
/// The funnel is attached at the start (the planner's assumption, in-hand pose of
/// [`funnel_insertion_params`]): the physics world starts with the cap already removed (not in the world), the arm at the scene's
/// start configuration, and the funnel between the open pads [`FUNNEL_PAD_GAP_M`] clear of its collar and
/// clear of the palm and the finger links (checked before the first step, recorded in
/// [`FunnelInsertionTrial::hand_clearance`]: an overlapping in-hand pose is an error); the gripper closes on
/// it at the physics parameters' finger speed and grip force for [`FUNNEL_GRASP_SETTLE_S`] (what that did is
/// [`FunnelInsertionTrial::grasp`]), then the plan (approach above the estimated port, descend 21 mm along
/// its axis, hold) runs against the true engine.
pub fn funnel_insertion_trial(
    inst: &SceneInstance,
    t_world_engine_estimate: &Isometry3<f64>,
    pose_source: &str,
) -> anyhow::Result<FunnelInsertionTrial> {
    funnel_insertion_trial_with(inst, t_world_engine_estimate, pose_source, &PhysicsParams::default())
}

/// [`funnel_insertion_trial`] in a physics world with `params`.
pub fn funnel_insertion_trial_with(
    inst: &SceneInstance,
    t_world_engine_estimate: &Isometry3<f64>,
    pose_source: &str,
    physics: &PhysicsParams,
) -> anyhow::Result<FunnelInsertionTrial> {
    let t0 = Instant::now();
    let r = &inst.robot;
    let q_start = r.arm_q.unwrap_or(ARM_Q_PARKED);
    let arm = Arm::iiwa(r.t_world_base, [r.head_pan, r.head_tilt], GRIPPER_MAX_OPENING_M)?;
    let engine_obj = inst.first_of_class(ObjectClass::Engine).context("the scene has no engine")?;
    let funnel_obj = inst.first_of_class(ObjectClass::Funnel).context("the scene has no funnel")?;
    let caps: Vec<&str> =
        inst.objects.iter().filter(|o| o.class == ObjectClass::Cap).map(|o| o.name.as_str()).collect();
    let mut excluded = caps.clone();
    excluded.push(&funnel_obj.name);
    let obstacles = world_from_scene(
        arm.collision.clone(),
        arm.t_world_base,
        inst,
        ObstacleModel::ExactEngine,
        &excluded,
    )?;
    let settings = PlannerSettings::for_arm(&arm);
    let attempts = funnel_insertion_attempts();
    let failed = |failure: String| FunnelInsertionTrial {
        pose_source: pose_source.into(),
        planned: false,
        success: false,
        failure: Some(failure),
        tip_depth_mm: f64::NAN,
        tip_radial_mm: f64::NAN,
        engine_shift_mm: 0.0,
        engine_rotation_deg: 0.0,
        peak_contact_force_n: 0.0,
        peak_funnel_engine_force_n: 0.0,
        slip_in_hand_mm: 0.0,
        grasp: None,
        hand_clearance: None,
        sim_s: 0.0,
        wall_s: t0.elapsed().as_secs_f64(),
    };
    let mut planned = None;
    let mut last_err = None;
    for params in attempts {
        match plan_funnel_insertion(
            &arm,
            &obstacles,
            &engine_obj.name,
            t_world_engine_estimate,
            &q_start,
            &settings,
            &params,
        ) {
            Ok(p) => {
                planned = Some((p, params));
                break;
            }
            Err(e) => last_err = Some(e),
        }
    }
    let Some((plan, params)) = planned else {
        let e = last_err.map_or_else(|| "no attempt".to_string(), |e| e.to_string());
        return Ok(failed(format!("planning: {e}")));
    };

    // The true scene, cap out, funnel in the hand.
    let mut truth = inst.clone();
    truth.objects.retain(|o| o.class != ObjectClass::Cap);
    let t_world_funnel_held = arm.world_tcp(&q_start) * params.t_tcp_funnel;
    for o in &mut truth.objects {
        if o.name == funnel_obj.name {
            o.t_world_object = t_world_funnel_held;
        }
    }
    let sys = system();
    let mut spec = sim::physics::setup::world_from_scene(&sys, &truth, &q_start)
        .context("building the physics world")?;
    // Pads FUNNEL_PAD_GAP_M outside the collar's flats (the collision collar has flat faces under the
    // pads, `sim::physics::decompose`), so the grip takes hold within a few milliseconds; from farther out the
    // funnel falls for as long as the pads travel and sits millimetres lower in the hand than planned.
    open_pads_around(&mut spec, funnel::FUNNEL_COLLAR_RADIUS_M, FUNNEL_PAD_GAP_M)
        .context("opening the gripper around the funnel")?;
    let mut world = PhysicsWorld::new(&spec, physics.clone()).context("creating the physics world")?;
    // The in-hand pose must be one the hand can hold: clear of the palm and the finger links, the pads
    // outside the collar. A funnel started inside the gripper is thrown out by kilonewton contacts and
    // pushes the fingers open before the grasp takes.
    let clearance = hand_clearance(&world, &funnel_obj.name)?;
    if clearance.other_m < 0.0 || clearance.pad_m < 0.0 {
        anyhow::bail!(
            "the funnel's in-hand pose overlaps the gripper: {:.2} mm into {} ({:.2} mm to the pads)",
            -clearance.other_m * 1e3,
            clearance.other_link,
            clearance.pad_m * 1e3
        );
    }
    let hold = ControlPlan {
        arm: JointPath {
            joint_names: world.arm_joint_names(),
            knots: vec![
                JointKnot { time_s: 0.0, positions: q_start.to_vec(), velocities: vec![0.0; 7] },
                JointKnot {
                    time_s: FUNNEL_GRASP_SETTLE_S,
                    positions: q_start.to_vec(),
                    velocities: vec![0.0; 7],
                },
            ],
        },
        gripper: vec![GripperEvent { time_s: 0.0, action: GripperAction::Close }],
    };
    world.set_plan(hold).context("loading the grasp hold")?;
    let grasp = run_grasp_settle(&mut world, &funnel_obj.name, names::TCP)?;
    let t_tcp_funnel_grasped =
        world.link_pose(names::TCP)?.inverse() * world.object_pose(&funnel_obj.name)?;
    world.reset_pair_stats();
    world.set_plan(control_plan(&plan.plan)).context("loading the plan")?;
    let mut monitor = TrialMonitor::new(&world, &funnel_obj.name, &engine_obj.name)?;
    let tip = funnel::t_funnel_tip();
    let port = engine::t_engine_port();
    monitor.run_plan(&mut world, 0.2, Some((&tip, &port)));
    let score = score_funnel_insertion(
        &world,
        &monitor,
        &tip,
        &port,
        engine::PORT_RADIUS_M,
        funnel::FUNNEL_TIP_OUTER_RADIUS_M,
        names::TCP,
        &t_tcp_funnel_grasped,
    )?;
    Ok(FunnelInsertionTrial {
        pose_source: pose_source.into(),
        planned: true,
        success: score.success,
        failure: score.failure.map(|f| sim::scoring::trial::mode_name(&f)),
        tip_depth_mm: score.tip_depth_m * 1e3,
        tip_radial_mm: score.tip_radial_m * 1e3,
        engine_shift_mm: score.engine_shift_m * 1e3,
        engine_rotation_deg: score.engine_rotation_rad.to_degrees(),
        peak_contact_force_n: monitor.peak_contact_n,
        peak_funnel_engine_force_n: monitor.peak_object_engine_n,
        slip_in_hand_mm: score.slip_in_hand_m * 1e3,
        grasp: Some(grasp),
        hand_clearance: Some(clearance),
        sim_s: world.time_s(),
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    //! The oracle ceiling (issue 4): trials planned from the true engine pose over seeded random placements
    //! within reach must all succeed, with the funnel kept in the hand. The quick test runs a few placements;
    //! the full 20 grasps / 50 insertions are `#[ignore]`d (`cargo test --release -p segicp-dsr --bin dsr
    //! oracle_ceiling -- --ignored`, or `dsr trial --task grasp -n 20` and `dsr trial --task insert -n 50`).
    use super::*;

    /// Largest motion of the funnel in the hand over an oracle insertion (m).
    const MAX_ORACLE_SLIP_M: f64 = 0.0005;

    /// Whether the gripper closed on the funnel without impulse: nothing but the pads touched the funnel or
    /// the robot, the squeeze stayed below twice the two pads' grip force plus the funnel's weight (the pads
    /// overshoot the 50 N by 10-25 N as they arrive), nothing penetrated by more than the solver's allowed
    /// 0.1 mm, the fingers did not open and the funnel moved less than 0.3 mm.
    fn clean_grasp(g: &GraspSettle) -> bool {
        let grip = PhysicsParams::default().grip_force_n;
        let weight = scenes::ObjectKind::Funnel.default_physics().mass_kg * 9.81;
        g.peak_other_force_n < 1.0
            && g.peak_pad_force_n < 2.0 * (2.0 * grip) + weight
            && g.max_penetration_m < 1e-4
            && g.opening_max_m <= g.opening_start_m + 1e-6
            && g.shift_in_hand_m < 3e-4
    }

    fn truth(inst: &SceneInstance) -> Isometry3<f64> {
        inst.first_of_class(ObjectClass::Engine).expect("engine").t_world_object
    }

    /// Runs `grasps` cap grasps and `insertions` funnel insertions on placements of seeds 1.. and lists every
    /// failure.
    fn ceiling(grasps: u64, insertions: u64) -> Vec<String> {
        let scene = scenes::Scene::resolve("oil_change").expect("builtin scene");
        let mut failures = Vec::new();
        for seed in 1..=grasps {
            let inst = random_placement_instance(&scene, seed).expect("placement");
            let d = cap_grasp_trial_detailed(&inst, &truth(&inst), "ground_truth").expect("trial");
            if !d.trial.success {
                failures.push(format!("grasp seed {seed}: {:?}", d.trial.failure));
            }
        }
        for seed in 1..=insertions {
            let inst = random_placement_instance(&scene, seed).expect("placement");
            let f = funnel_insertion_trial(&inst, &truth(&inst), "ground_truth").expect("trial");
            if !f.success {
                failures.push(format!("insertion seed {seed}: {:?}", f.failure));
            } else if let Some(g) = f.grasp.as_ref().filter(|g| !clean_grasp(g)) {
                failures.push(format!("insertion seed {seed}: the grasp took with an impulse: {g:?}"));
            } else if f.slip_in_hand_mm * 1e-3 >= MAX_ORACLE_SLIP_M {
                failures.push(format!(
                    "insertion seed {seed}: funnel moved {:.2} mm in the hand",
                    f.slip_in_hand_mm
                ));
            }
        }
        failures
    }

    #[test]
    fn oracle_trials_succeed_on_a_few_random_placements() {
        let failures = ceiling(2, 3);
        assert!(failures.is_empty(), "{failures:#?}");
    }

    /// The record's peak contact force is the funnel's contact with the port when it touches: planned 4 mm off
    /// in world x (more than the 3.5 mm tip-to-bore clearance), the tip lands on the rim and the record holds
    /// that force (tens of newtons), not 0. An oracle insertion records 0 N because nothing but the pads
    /// touches the funnel or the robot (the tip clears the bore by over 3 mm).
    #[test]
    fn an_insertion_on_the_rim_records_the_rim_force_as_its_peak() {
        let scene = scenes::Scene::resolve("oil_change").expect("builtin scene");
        let inst = random_placement_instance(&scene, 1).expect("placement");
        let t_est = offset_pose(&truth(&inst), &Vector3::new(0.004, 0.0, 0.0), 0.0);
        let f = funnel_insertion_trial(&inst, &t_est, "offset").expect("trial");
        assert!(f.planned && !f.success, "{f:?}");
        assert_eq!(f.failure.as_deref(), Some("rim_collision"), "{f:?}");
        assert!(
            f.peak_funnel_engine_force_n > 5.0,
            "funnel-engine peak {:.2} N",
            f.peak_funnel_engine_force_n
        );
        assert!(
            f.peak_contact_force_n >= f.peak_funnel_engine_force_n,
            "peak {:.2} N below the funnel-engine {:.2} N",
            f.peak_contact_force_n,
            f.peak_funnel_engine_force_n
        );
    }

    #[test]
    #[ignore = "full oracle ceiling, several minutes: 20 grasps and 50 insertions"]
    fn oracle_ceiling_20_grasps_50_insertions() {
        let failures = ceiling(20, 50);
        assert!(failures.is_empty(), "{failures:#?}");
    }
}
