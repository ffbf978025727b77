//! The trajectory validator: names, timing, limits, collisions, singularity distance, gravity torque.

use nalgebra::{Isometry3, Point3, Vector3};
use robots::models::names;
use scenes::SceneInstance;

use super::violation::{RunCollector, ValidationReport, ValidationSummary, ViolationKind};
use crate::arm::Arm;
use crate::collision::{world_from_scene, CollisionWorld, ObstacleModel, PairKind};
use crate::error::PlanningError;
use crate::trajectory::{JointTrajectory, MotionLimits};

/// What the validator checks against (documented defaults).
#[derive(Clone, Debug, PartialEq)]
pub struct ValidationConfig {
    /// Velocity, acceleration and jerk limits. Default [`MotionLimits::validation`] (URDF velocity,
    /// 5 rad/s², 50 rad/s³).
    pub limits: MotionLimits,
    /// Pairs closer than this are collisions (m). Default 0.005 m.
    pub collision_margin_m: f64,
    /// Manipulability `sqrt(det(J Jᵀ))` of the TCP Jacobian below this is a singularity. Default 0.005.
    pub min_manipulability: f64,
    /// Gravity torque above this fraction of the URDF effort limit is a violation. Default 1.0.
    pub effort_fraction: f64,
    /// Mass held at the TCP (kg), included in the gravity torque. Default 0.
    pub payload_kg: f64,
    /// Given velocities may differ from the central finite differences by this much plus 10 % (rad/s).
    /// Default 0.05 rad/s.
    pub velocity_mismatch_tolerance: f64,
    /// Largest joint step between collision checks (rad); longer gaps between points are subdivided.
    /// Default 0.02 rad.
    pub collision_step_rad: f64,
}

impl ValidationConfig {
    /// Defaults for an arm.
    pub fn for_arm(arm: &Arm) -> ValidationConfig {
        ValidationConfig {
            limits: MotionLimits::validation(&arm.chain_tcp),
            collision_margin_m: 0.005,
            min_manipulability: 0.005,
            effort_fraction: 1.0,
            payload_kg: 0.0,
            velocity_mismatch_tolerance: 0.05,
            collision_step_rad: 0.02,
        }
    }
}

/// Validates arm trajectories against one robot model and one static scene.
pub struct Validator {
    arm: Arm,
    world: CollisionWorld,
    config: ValidationConfig,
    /// For each arm joint: the tree links it carries (index, mass, COM in the link frame).
    carried: Vec<Vec<(usize, f64, Point3<f64>)>>,
    tcp_link: usize,
}

impl Validator {
    /// A validator for `arm` among the obstacles of `world` (whose robot model should be `arm.collision`).
    pub fn new(arm: Arm, world: CollisionWorld, config: ValidationConfig) -> Validator {
        let tree = &arm.tree;
        let mut carried = Vec::new();
        for cj in &arm.chain_tcp.joints {
            let ji = tree.joint_index(&cj.name).expect("chain joints come from the tree");
            let child = tree.joints()[ji].child;
            let mut links = Vec::new();
            for (li, link) in tree.links().iter().enumerate() {
                // Is `child` an ancestor of (or equal to) link li?
                let mut l = li;
                let below = loop {
                    if l == child.0 {
                        break true;
                    }
                    match tree.links()[l].parent_joint {
                        Some(j) => l = tree.joints()[j].parent.0,
                        None => break false,
                    }
                };
                if let (true, Some(inertial)) = (below, &link.inertial) {
                    links.push((li, inertial.mass, Point3::from(inertial.t_link_com.translation.vector)));
                }
            }
            carried.push(links);
        }
        let tcp_link = tree.link_id(names::TCP).map(|l| l.0).unwrap_or(0);
        Validator { arm, world, config, carried, tcp_link }
    }

    /// A validator for the robot as placed in `scene` (torso pose, head angles), gripper open, every scene
    /// object an obstacle (engine exact, the rest convex hulls).
    ///
    /// # Errors
    /// Model or obstacle construction errors.
    pub fn for_scene(scene: &SceneInstance) -> Result<Validator, PlanningError> {
        let r = &scene.robot;
        let arm =
            Arm::iiwa(r.t_world_base, [r.head_pan, r.head_tilt], robots::models::GRIPPER_MAX_OPENING_M)?;
        let world = world_from_scene(
            arm.collision.clone(),
            arm.t_world_base,
            scene,
            ObstacleModel::ExactEngine,
            &[],
        )?;
        let config = ValidationConfig::for_arm(&arm);
        Ok(Validator::new(arm, world, config))
    }

    /// The configuration.
    pub fn config(&self) -> &ValidationConfig {
        &self.config
    }

    /// Mutable configuration.
    pub fn config_mut(&mut self) -> &mut ValidationConfig {
        &mut self.config
    }

    /// The arm model.
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// The collision world (e.g. to allow intended contacts).
    pub fn world_mut(&mut self) -> &mut CollisionWorld {
        &mut self.world
    }

    /// Checks a trajectory and reports every violation.
    pub fn validate(&mut self, traj: &JointTrajectory) -> ValidationReport {
        let mut runs = RunCollector::default();
        let arm_names = self.arm.chain_tcp.joint_names();
        // Map trajectory columns to chain joints.
        let mut column = vec![None; arm_names.len()];
        for (c, name) in traj.joint_names.iter().enumerate() {
            match arm_names.iter().position(|a| a == name) {
                Some(k) => column[k] = Some(c),
                None => runs.add(ViolationKind::UnknownJoint, name, 0, 0.0, 0.0, 0.0, 0.0),
            }
        }
        for (k, c) in column.iter().enumerate() {
            if c.is_none() {
                runs.add(ViolationKind::MissingJoint, &arm_names[k], 0, 0.0, 0.0, 0.0, 0.0);
            }
        }
        let mut summary = ValidationSummary {
            points: traj.points.len(),
            duration_s: traj.duration(),
            ..Default::default()
        };
        if column.iter().any(Option::is_none) || traj.joint_names.len() != arm_names.len() {
            return ValidationReport { violations: runs.finish(), summary };
        }
        let column: Vec<usize> = column.into_iter().flatten().collect();
        let n = arm_names.len();
        let q: Vec<Vec<f64>> =
            traj.points.iter().map(|p| column.iter().map(|&c| p.positions[c]).collect()).collect();
        let t: Vec<f64> = traj.points.iter().map(|p| p.time_s).collect();
        self.check_time_and_limits(traj, &q, &t, &column, &arm_names, &mut runs, &mut summary);
        self.check_geometry(&q, &t, &arm_names, &mut runs, &mut summary);
        let _ = n;
        ValidationReport { violations: runs.finish(), summary }
    }

    #[allow(clippy::too_many_arguments)]
    fn check_time_and_limits(
        &self,
        traj: &JointTrajectory,
        q: &[Vec<f64>],
        t: &[f64],
        column: &[usize],
        names: &[String],
        runs: &mut RunCollector,
        summary: &mut ValidationSummary,
    ) {
        let chain = &self.arm.chain_tcp;
        let lim = &self.config.limits;
        let m = q.len();
        let n = names.len();
        for i in 0..m.saturating_sub(1) {
            let dt = t[i + 1] - t[i];
            if dt <= 0.0 {
                runs.add(ViolationKind::NonMonotonicTime, "time_s", i + 1, t[i + 1], dt, 0.0, -dt);
            }
        }
        for (i, qi) in q.iter().enumerate() {
            for k in 0..n {
                let j = &chain.joints[k];
                let over = (qi[k] - j.upper).max(j.lower - qi[k]);
                if over > 1e-9 {
                    let limit = if qi[k] > j.upper { j.upper } else { j.lower };
                    runs.add(ViolationKind::PositionLimit, &names[k], i, t[i], qi[k], limit, over);
                }
            }
            if let Some(v) = &traj.points[i].velocities {
                for k in 0..n {
                    runs.check_bound(
                        ViolationKind::VelocityLimit,
                        &names[k],
                        i,
                        t[i],
                        v[column[k]],
                        lim.velocity[k],
                        &mut summary.max_velocity_ratio,
                    );
                }
            }
        }
        // Finite differences over strictly increasing intervals only.
        let ok = |i: usize| t[i + 1] - t[i] > 0.0;
        let vel_mid: Vec<Option<Vec<f64>>> = (0..m.saturating_sub(1))
            .map(|i| ok(i).then(|| (0..n).map(|k| (q[i + 1][k] - q[i][k]) / (t[i + 1] - t[i])).collect()))
            .collect();
        for (i, v) in vel_mid.iter().enumerate() {
            let Some(v) = v else { continue };
            let tm = 0.5 * (t[i] + t[i + 1]);
            for k in 0..n {
                runs.check_bound(
                    ViolationKind::VelocityLimit,
                    &names[k],
                    i,
                    tm,
                    v[k],
                    lim.velocity[k],
                    &mut summary.max_velocity_ratio,
                );
            }
        }
        // Accelerations at interior points, and given velocities against central differences.
        let mut acc: Vec<Option<Vec<f64>>> = vec![None; m];
        for i in 1..m.saturating_sub(1) {
            let (Some(a), Some(b)) = (&vel_mid[i - 1], &vel_mid[i]) else { continue };
            let h = 0.5 * (t[i + 1] - t[i - 1]);
            let ai: Vec<f64> = (0..n).map(|k| (b[k] - a[k]) / h).collect();
            for k in 0..n {
                runs.check_bound(
                    ViolationKind::AccelerationLimit,
                    &names[k],
                    i,
                    t[i],
                    ai[k],
                    lim.acceleration[k],
                    &mut summary.max_acceleration_ratio,
                );
            }
            if let Some(v) = &traj.points[i].velocities {
                // Central difference weighted for uneven spacing.
                let (h0, h1) = (t[i] - t[i - 1], t[i + 1] - t[i]);
                for k in 0..n {
                    let fd = (a[k] * h1 + b[k] * h0) / (h0 + h1);
                    let given = v[column[k]];
                    let tol = self.config.velocity_mismatch_tolerance + 0.1 * fd.abs();
                    if (given - fd).abs() > tol {
                        runs.add(
                            ViolationKind::VelocityMismatch,
                            &names[k],
                            i,
                            t[i],
                            given,
                            fd,
                            (given - fd).abs() - tol,
                        );
                    }
                }
            }
            acc[i] = Some(ai);
        }
        for i in 1..m.saturating_sub(2) {
            let (Some(a0), Some(a1)) = (&acc[i], &acc[i + 1]) else { continue };
            let h = t[i + 1] - t[i];
            for k in 0..n {
                runs.check_bound(
                    ViolationKind::JerkLimit,
                    &names[k],
                    i,
                    0.5 * (t[i] + t[i + 1]),
                    (a1[k] - a0[k]) / h,
                    lim.jerk[k],
                    &mut summary.max_jerk_ratio,
                );
            }
        }
    }

    fn check_geometry(
        &mut self,
        q: &[Vec<f64>],
        t: &[f64],
        names: &[String],
        runs: &mut RunCollector,
        summary: &mut ValidationSummary,
    ) {
        let chain = self.arm.chain_tcp.clone();
        let n = chain.dof();
        let mut frames = vec![Isometry3::identity(); n];
        let margin = self.config.collision_margin_m;
        let report_range = margin.max(0.05);
        summary.min_manipulability = f64::INFINITY;
        let mut sample = 0usize;
        let mut min_d = f64::INFINITY;
        let mut min_pair = None;
        for i in 0..q.len() {
            // Collision checks at the point and at subdivisions of the gap to the next one.
            let next = q.get(i + 1);
            let gap = next
                .map(|b| q[i].iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max))
                .unwrap_or(0.0);
            let subs = if next.is_some() {
                (gap / self.config.collision_step_rad).ceil().max(1.0) as usize
            } else {
                1
            };
            for s in 0..subs {
                let f = s as f64 / subs as f64;
                let qs: Vec<f64> = match next {
                    Some(b) if s > 0 => q[i].iter().zip(b).map(|(x, y)| x + f * (y - x)).collect(),
                    _ => q[i].clone(),
                };
                let ts = match t.get(i + 1) {
                    Some(&t1) if s > 0 => t[i] + f * (t1 - t[i]),
                    _ => t[i],
                };
                chain.frames_into(&qs, &mut frames);
                let pairs = self.world.pairs_within(&frames, report_range).to_vec();
                for p in pairs {
                    let (a, b) = self.world.pair_names(&p.kind);
                    let subject = format!("{a} / {b}");
                    if p.distance < min_d {
                        min_d = p.distance;
                        min_pair = Some(subject.clone());
                    }
                    if p.distance < margin {
                        let kind = match p.kind {
                            PairKind::SelfCollision { .. } => ViolationKind::SelfCollision,
                            PairKind::Environment { .. } => ViolationKind::EnvironmentCollision,
                        };
                        runs.add(kind, &subject, sample, ts, p.distance, margin, margin - p.distance);
                    }
                }
                sample += 1;
            }
            // Singularity distance and gravity torque at the points.
            let w = chain.manipulability(&q[i]);
            summary.min_manipulability = summary.min_manipulability.min(w);
            if w < self.config.min_manipulability {
                runs.add(
                    ViolationKind::Singularity,
                    "arm",
                    i,
                    t[i],
                    w,
                    self.config.min_manipulability,
                    self.config.min_manipulability - w,
                );
            }
            let tau = self.gravity_torque(&q[i]);
            for k in 0..n {
                let effort = chain.joints[k].effort * self.config.effort_fraction;
                let r = tau[k].abs() / effort;
                summary.max_torque_ratio = summary.max_torque_ratio.max(r);
                if r > 1.0 {
                    runs.add(
                        ViolationKind::GravityTorque,
                        &names[k],
                        i,
                        t[i],
                        tau[k],
                        effort,
                        tau[k].abs() - effort,
                    );
                }
            }
        }
        if min_d.is_finite() {
            summary.min_distance_m = Some(min_d);
            summary.min_distance_pair = min_pair;
        }
    }

    /// Joint torques (N·m) that hold the arm still at `q_arm` against gravity (−z of the world), from the
    /// URDF inertials of every link each joint carries plus the payload at the TCP.
    pub fn gravity_torque(&self, q_arm: &[f64]) -> Vec<f64> {
        let tree = &self.arm.tree;
        let q_tree = self.arm.tree_q(q_arm);
        let poses = tree.link_poses(&q_tree);
        let to_world = self.arm.t_world_torso;
        let g = Vector3::new(0.0, 0.0, -9.81);
        self.arm
            .chain_tcp
            .joints
            .iter()
            .zip(&self.carried)
            .map(|(cj, links)| {
                let ji = tree.joint_index(&cj.name).expect("chain joints come from the tree");
                let child = tree.joints()[ji].child.0;
                let t_child = to_world * poses[child];
                let axis = t_child.rotation * cj.axis.into_inner();
                let origin = Point3::from(t_child.translation.vector);
                let mut tau = 0.0;
                for &(li, mass, com) in links {
                    let c = to_world * poses[li] * com;
                    tau -= axis.dot(&(c - origin).cross(&(mass * g)));
                }
                if self.config.payload_kg > 0.0 {
                    let c = to_world * poses[self.tcp_link] * Point3::origin();
                    tau -= axis.dot(&(c - origin).cross(&(self.config.payload_kg * g)));
                }
                tau
            })
            .collect()
    }
}
