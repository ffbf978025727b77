//! A task plan: timed joint trajectory, its named segments, and gripper events; plus the segment builder
//! shared by the planners (joint moves, straight tool lines, dwells) with collision checks per segment.

use nalgebra::Isometry3;
use serde::Serialize;

use crate::arm::Arm;
use crate::collision::CollisionWorld;
use crate::error::PlanningError;
use crate::ik::{IkParams, IkSolver};
use crate::trajectory::{
    straight_line, time_parametrise, JointSpline, JointTrajectory, LineSpacing, MotionLimits, TrajectoryPoint,
};

/// How a segment moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum SegmentKind {
    /// Straight line in joint space.
    Joint,
    /// Straight line of the TCP in Cartesian space.
    Cartesian,
    /// Standing still (e.g. while the gripper closes).
    Dwell,
}

/// A named part of a plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanSegment {
    /// Name ("approach", "descend", ...).
    pub name: String,
    /// Kind.
    pub kind: SegmentKind,
    /// Start time in the plan's trajectory (s).
    pub t_start: f64,
    /// End time (s).
    pub t_end: f64,
}

/// Gripper command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum GripperCommand {
    /// Open to `width_m`.
    Open,
    /// Close until contact, aiming at `width_m`.
    Close,
}

/// A gripper command at a time of the plan.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GripperEvent {
    /// When (s, plan time).
    pub time_s: f64,
    /// What.
    pub command: GripperCommand,
    /// Target opening between the pads (m).
    pub width_m: f64,
}

/// A complete plan: what a controller executes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TaskPlan {
    /// Plan name.
    pub name: String,
    /// The arm trajectory (the seven iiwa joints), one continuous timeline.
    pub trajectory: JointTrajectory,
    /// Its segments, in order.
    pub segments: Vec<PlanSegment>,
    /// Gripper commands, in time order.
    pub gripper_events: Vec<GripperEvent>,
}

impl TaskPlan {
    /// The segment with this name.
    pub fn segment(&self, name: &str) -> Option<&PlanSegment> {
        self.segments.iter().find(|s| s.name == name)
    }

    /// Arm positions at the end of a named segment.
    pub fn positions_at_end_of(&self, name: &str) -> Option<Vec<f64>> {
        self.segment(name).and_then(|s| self.trajectory.positions_at(s.t_end))
    }
}

/// Settings common to the planners.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannerSettings {
    /// Motion limits for time parametrisation. Default [`MotionLimits::planning`].
    pub limits: MotionLimits,
    /// Sample period of the output trajectory (s). Default 0.01 s.
    pub dt: f64,
    /// Clearance every segment must keep from non-allowed obstacles and between non-adjacent links (m).
    /// Default 0.007 m (the validator's default margin is 0.005 m).
    pub clearance_m: f64,
    /// Straight-line waypoint spacing.
    pub spacing: LineSpacing,
    /// IK settings (tolerances, restarts, seed).
    pub ik: IkParams,
}

impl PlannerSettings {
    /// Defaults for an arm.
    pub fn for_arm(arm: &Arm) -> PlannerSettings {
        PlannerSettings {
            limits: MotionLimits::planning(&arm.chain_tcp),
            dt: 0.01,
            clearance_m: 0.007,
            spacing: LineSpacing::default(),
            ik: IkParams::default(),
        }
    }
}

/// Segments must keep the TCP Jacobian's manipulability above this (the validator's default threshold is
/// 0.005).
pub const MIN_MANIPULABILITY: f64 = 0.006;

/// Margin inside the joint ranges for planned waypoints (rad).
pub const LIMIT_MARGIN_RAD: f64 = 0.005;

/// The chain with its joint ranges shrunk by [`LIMIT_MARGIN_RAD`] at both ends.
pub(crate) fn inset_chain(chain: &crate::kinematics::SerialChain) -> crate::kinematics::SerialChain {
    let mut c = chain.clone();
    for j in &mut c.joints {
        j.lower += LIMIT_MARGIN_RAD;
        j.upper -= LIMIT_MARGIN_RAD;
    }
    c
}

/// Builds a plan segment by segment, checking each against a collision world.
pub(crate) struct PlanBuilder<'a> {
    pub arm: &'a Arm,
    pub settings: &'a PlannerSettings,
    pub ik: IkSolver,
    pub plan: TaskPlan,
    pub q: Vec<f64>,
}

impl<'a> PlanBuilder<'a> {
    pub fn new(name: &str, arm: &'a Arm, settings: &'a PlannerSettings, q_start: &[f64]) -> PlanBuilder<'a> {
        let names = arm.chain_tcp.joint_names();
        let mut trajectory = JointTrajectory::new(names);
        trajectory.points.push(TrajectoryPoint {
            time_s: 0.0,
            positions: q_start.to_vec(),
            velocities: Some(vec![0.0; q_start.len()]),
        });
        // IK keeps this far inside the joint ranges, so the spline through the waypoints cannot overshoot a
        // limit that a waypoint touches.
        let chain = inset_chain(&arm.chain_tcp);
        PlanBuilder {
            arm,
            settings,
            ik: IkSolver::new(chain, settings.ik.clone()),
            plan: TaskPlan {
                name: name.into(),
                trajectory,
                segments: Vec::new(),
                gripper_events: Vec::new(),
            },
            q: q_start.to_vec(),
        }
    }

    fn push(
        &mut self,
        name: &str,
        kind: SegmentKind,
        seg: JointTrajectory,
        world: &mut CollisionWorld,
    ) -> Result<(), PlanningError> {
        check_clearance(world, self.arm, &seg, self.settings.clearance_m, name)?;
        let t_start = self.plan.trajectory.duration();
        self.plan.trajectory.append(&seg);
        let t_end = self.plan.trajectory.duration();
        self.plan.segments.push(PlanSegment { name: name.into(), kind, t_start, t_end });
        if let Some(q) = self.plan.trajectory.last_positions() {
            self.q = q.to_vec();
        }
        Ok(())
    }

    /// Joint-space move to `q_goal`.
    pub fn joint_move(
        &mut self,
        name: &str,
        q_goal: &[f64],
        world: &mut CollisionWorld,
    ) -> Result<(), PlanningError> {
        let spline = JointSpline::new(vec![self.q.clone(), q_goal.to_vec()]);
        let seg = time_parametrise(
            &spline,
            &self.settings.limits,
            self.settings.dt,
            &self.plan.trajectory.joint_names,
        );
        self.push(name, SegmentKind::Joint, seg, world)
    }

    /// Joint move to `q_goal` named "approach". If the direct move is not collision-free, goes through a
    /// via posture first (segment "retract"): the start with the shoulder leaned forward, the ready posture
    /// ([`crate::arm::Q_READY`]) turned to the goal's base angle, the ready posture itself, or the start turned
    /// to the goal's base angle.
    pub fn approach(&mut self, q_goal: &[f64], world: &mut CollisionWorld) -> Result<(), PlanningError> {
        let saved = (self.plan.clone(), self.q.clone());
        let direct = match self.joint_move("approach", q_goal, world) {
            Ok(()) => return Ok(()),
            Err(e) => e,
        };
        let mut turned_ready = crate::arm::Q_READY.to_vec();
        turned_ready[0] = q_goal[0];
        let mut turned_start = saved.1.clone();
        turned_start[0] = q_goal[0];
        // Leaning the shoulder forward first takes the elbow away from the head.
        let mut leaning = saved.1.clone();
        leaning[1] = crate::arm::Q_READY[1];
        for via in [leaning, turned_ready, crate::arm::Q_READY.to_vec(), turned_start] {
            (self.plan, self.q) = saved.clone();
            if self.joint_move("retract", &via, world).is_ok()
                && self.joint_move("approach", q_goal, world).is_ok()
            {
                return Ok(());
            }
        }
        (self.plan, self.q) = saved;
        Err(direct)
    }

    /// Straight TCP line to `t_base_tcp_goal` (pose of the TCP in the arm base frame).
    pub fn line(
        &mut self,
        name: &str,
        t_base_tcp_goal: &Isometry3<f64>,
        world: &mut CollisionWorld,
    ) -> Result<(), PlanningError> {
        let waypoints = straight_line(&mut self.ik, &self.q, t_base_tcp_goal, self.settings.spacing, name)?;
        let spline = JointSpline::new(waypoints);
        let seg = time_parametrise(
            &spline,
            &self.settings.limits,
            self.settings.dt,
            &self.plan.trajectory.joint_names,
        );
        self.push(name, SegmentKind::Cartesian, seg, world)
    }

    /// Stand still for `duration` seconds.
    pub fn dwell(
        &mut self,
        name: &str,
        duration: f64,
        world: &mut CollisionWorld,
    ) -> Result<(), PlanningError> {
        let dt = self.settings.dt;
        let steps = (duration / dt).ceil().max(1.0) as usize;
        let mut seg = JointTrajectory::new(self.plan.trajectory.joint_names.clone());
        for k in 0..=steps {
            seg.points.push(TrajectoryPoint {
                time_s: k as f64 * dt,
                positions: self.q.clone(),
                velocities: Some(vec![0.0; self.q.len()]),
            });
        }
        self.push(name, SegmentKind::Dwell, seg, world)
    }

    /// A gripper event now.
    pub fn gripper(&mut self, command: GripperCommand, width_m: f64) {
        let time_s = self.plan.trajectory.duration();
        self.plan.gripper_events.push(GripperEvent { time_s, command, width_m });
    }
}

/// Fails near a singularity, or with the closest offending pair if any sample of `seg` (subdivided to ≤ 0.02 rad joint steps) comes
/// closer than `clearance` to a non-allowed obstacle or self pair.
pub(crate) fn check_clearance(
    world: &mut CollisionWorld,
    arm: &Arm,
    seg: &JointTrajectory,
    clearance: f64,
    name: &str,
) -> Result<(), PlanningError> {
    let chain = &arm.chain_tcp;
    let mut frames = vec![Isometry3::identity(); chain.dof()];
    for w in seg.points.windows(2).map(Some).chain(std::iter::once(None)) {
        let (a, b) = match w {
            Some(w) => (&w[0], Some(&w[1])),
            None => match seg.points.last() {
                Some(p) => (p, None),
                None => break,
            },
        };
        let gap = b
            .map(|b| a.positions.iter().zip(&b.positions).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max))
            .unwrap_or(0.0);
        let subs = (gap / 0.02).ceil().max(1.0) as usize;
        for s in 0..subs {
            let f = s as f64 / subs as f64;
            let q: Vec<f64> = match b {
                Some(b) => a.positions.iter().zip(&b.positions).map(|(x, y)| x + f * (y - x)).collect(),
                None => a.positions.clone(),
            };
            let w = chain.manipulability(&q);
            if w < MIN_MANIPULABILITY {
                return Err(PlanningError::PlanFailed {
                    plan: name.into(),
                    reason: format!("near a singularity (manipulability {w:.5}) at t = {:.3} s", a.time_s),
                });
            }
            chain.frames_into(&q, &mut frames);
            if let Some(p) = world.min_distance(&frames, clearance) {
                let (x, y) = world.pair_names(&p.kind);
                return Err(PlanningError::PlanFailed {
                    plan: name.into(),
                    reason: format!(
                        "{x} / {y} at {:.4} m (clearance {clearance} m) at t = {:.3} s",
                        p.distance, a.time_s
                    ),
                });
            }
            if b.is_none() {
                break;
            }
        }
    }
    Ok(())
}
