//! Shared fixtures of the physics tests: the task scene, a damped-least-squares IK on the robots crate's
//! kinematics (planning is not wired in yet), and straight-line Cartesian plans turned into joint paths.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector, Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};
use robots::models::{names, SystemModel};
use scenes::objects::{engine, ObjectKind};
use sim::physics::setup::{object_of_kind, open_pads_around, system_world};
use sim::physics::{
    ControlPlan, GripperAction, GripperEvent, JointKnot, JointPath, PhysicsParams, PhysicsWorld, WorldSpec,
};

/// Head pan/tilt used by the fixtures (rad).
pub const HEAD: [f64; 2] = [0.0, -0.6];
/// A comfortable arm configuration above the table (rad).
pub const Q_READY: [f64; 7] = [0.0, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0];

/// Pose of the table frame in the world.
pub fn t_world_table() -> Isometry3<f64> {
    Isometry3::translation(0.75, 0.0, 0.0)
}

/// Pose of the engine in the world (on the table top, turned so the port faces the robot).
pub fn t_world_engine() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.72, 0.02, 0.72),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.0),
    )
}

/// The true port frame in the world.
pub fn t_world_port() -> Isometry3<f64> {
    t_world_engine() * engine::t_engine_port()
}

/// The world: robot at the origin, table, engine, and (if `with_cap`) the cap seated in the port; extra
/// objects appended.
pub fn task_world(with_cap: bool, extra: Vec<sim::physics::ObjectSpec>) -> PhysicsWorld {
    task_world_at(with_cap, extra, &Q_READY)
}

/// [`task_world`] with the arm starting at `q0`.
pub fn task_world_at(with_cap: bool, extra: Vec<sim::physics::ObjectSpec>, q0: &[f64; 7]) -> PhysicsWorld {
    task_world_with(with_cap, extra, q0, PhysicsParams::default())
}

/// [`task_world_at`] with the given physics parameters.
pub fn task_world_with(
    with_cap: bool,
    extra: Vec<sim::physics::ObjectSpec>,
    q0: &[f64; 7],
    params: PhysicsParams,
) -> PhysicsWorld {
    let system = robots::models::system();
    let mut objects = vec![
        object_of_kind("table", &ObjectKind::Table, t_world_table()),
        object_of_kind("engine", &ObjectKind::Engine, t_world_engine()),
    ];
    if with_cap {
        objects.push(object_of_kind(
            "cap",
            &ObjectKind::Cap,
            t_world_engine() * scenes::objects::t_engine_cap_seated(),
        ));
    }
    objects.extend(extra);
    let spec = system_world(&system, Isometry3::identity(), HEAD, q0, objects).unwrap();
    PhysicsWorld::new(&spec, params).unwrap()
}

/// System configuration with the fixture head, arm `q`, gripper open.
fn system_q(arm: &[f64; 7]) -> Vec<f64> {
    SystemModel::compose_q(HEAD, arm, 0.085)
}

/// Damped-least-squares IK for the `tcp` frame (world = system root frame here), from `seed`.
pub fn ik(system: &SystemModel, target: &Isometry3<f64>, seed: &[f64; 7]) -> [f64; 7] {
    let tree = &system.tree;
    let tcp = tree.link_id(names::TCP).unwrap();
    let mut q = system_q(seed);
    let arm = SystemModel::arm_joint_range();
    let limits = tree.joint_limits();
    for _ in 0..200 {
        let t = tree.link_pose(&q, tcp);
        let dp = target.translation.vector - t.translation.vector;
        let dr = (target.rotation * t.rotation.inverse()).scaled_axis();
        let err = Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
        if dp.norm() < 1e-7 && dr.norm() < 1e-7 {
            break;
        }
        let j_full = tree.jacobian(&q, tcp, &nalgebra::Point3::origin());
        let j = DMatrix::from_fn(6, 7, |r, c| j_full[(r, arm.start + c)]);
        let lambda2 = 1e-6;
        let jjt = &j * j.transpose() + DMatrix::identity(6, 6) * lambda2;
        let e = DVector::from_column_slice(err.as_slice());
        let dq = j.transpose() * jjt.lu().solve(&e).unwrap();
        for c in 0..7 {
            let i = arm.start + c;
            q[i] = (q[i] + dq[c]).clamp(limits[i].lower, limits[i].upper);
        }
    }
    SystemModel::arm_q(&q)
}

/// World pose of the tcp at arm `q` (fixture head).
pub fn fk_tcp(system: &SystemModel, arm: &[f64; 7]) -> Isometry3<f64> {
    let tcp = system.tree.link_id(names::TCP).unwrap();
    system.tree.link_pose(&system_q(arm), tcp)
}

/// Top-down tcp pose (approach −z, fingers closing along world y) at `p`.
pub fn top_down(p: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    )
}

/// A Cartesian plan builder: straight tcp segments at a speed, dwell, gripper events; sampled every 10 ms,
/// solved by IK and differentiated for joint velocities.
pub struct CartesianPlan {
    system: SystemModel,
    times: Vec<f64>,
    qs: Vec<[f64; 7]>,
    gripper: Vec<GripperEvent>,
    pose: Isometry3<f64>,
}

impl CartesianPlan {
    /// Starts at arm configuration `q0`.
    pub fn new(q0: [f64; 7]) -> Self {
        let system = robots::models::system();
        let pose = fk_tcp(&system, &q0);
        Self { system, times: vec![0.0], qs: vec![q0], gripper: Vec::new(), pose }
    }

    fn t(&self) -> f64 {
        *self.times.last().unwrap()
    }

    /// Moves the tcp to `target` along a straight line (slerped orientation) with a smooth (min-jerk) time
    /// law and peak speed about `speed` m/s.
    pub fn move_to(&mut self, target: Isometry3<f64>, speed: f64) -> &mut Self {
        let start = self.pose;
        let dist = (target.translation.vector - start.translation.vector).norm();
        let ang = start.rotation.angle_to(&target.rotation);
        // Min-jerk peak speed is 1.875 x the mean.
        let duration = (1.875 * dist / speed).max(ang / 1.0).max(0.05);
        let n = (duration / 0.01).ceil() as usize;
        let t0 = self.t();
        for k in 1..=n {
            let s = k as f64 / n as f64;
            let s = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
            let p = start.translation.vector.lerp(&target.translation.vector, s);
            let r = start.rotation.slerp(&target.rotation, s);
            let pose = Isometry3::from_parts(Translation3::from(p), r);
            let q = ik(&self.system, &pose, self.qs.last().unwrap());
            self.times.push(t0 + duration * k as f64 / n as f64);
            self.qs.push(q);
        }
        self.pose = target;
        self
    }

    /// Holds still for `d` s.
    pub fn wait(&mut self, d: f64) -> &mut Self {
        let q = *self.qs.last().unwrap();
        self.times.push(self.t() + d);
        self.qs.push(q);
        self
    }

    /// Gripper command now.
    pub fn gripper(&mut self, action: GripperAction) -> &mut Self {
        self.gripper.push(GripperEvent { time_s: self.t(), action });
        self
    }

    /// The joint-space plan: knots with central-difference velocities (zero at the ends and at dwells).
    pub fn build(&self) -> ControlPlan {
        let n = self.times.len();
        let mut knots = Vec::with_capacity(n);
        for i in 0..n {
            let v: Vec<f64> = (0..7)
                .map(|j| {
                    if i == 0 || i == n - 1 {
                        return 0.0;
                    }
                    let (a, b) = (&self.qs[i - 1], &self.qs[i + 1]);
                    let v = (b[j] - a[j]) / (self.times[i + 1] - self.times[i - 1]);
                    // Zero velocity at dwell boundaries (a segment with no motion next to it).
                    if self.qs[i] == self.qs[i - 1] || self.qs[i] == self.qs[i + 1] {
                        0.0
                    } else {
                        v
                    }
                })
                .collect();
            knots.push(JointKnot { time_s: self.times[i], positions: self.qs[i].to_vec(), velocities: v });
        }
        ControlPlan {
            arm: JointPath { joint_names: names::JOINTS_ARM.iter().map(|s| s.to_string()).collect(), knots },
            gripper: self.gripper.clone(),
        }
    }

    /// Current tcp target pose.
    pub fn pose(&self) -> Isometry3<f64> {
        self.pose
    }
}

/// Angle between the held funnel's axis and the approach axis (rad): the insertion trials' 80°
/// (`FUNNEL_HOLD_PHI_RAD` of the `dsr` trials), where the bowl clears the palm and the finger links.
pub const FUNNEL_HOLD_PHI_RAD: f64 = 80.0 * std::f64::consts::PI / 180.0;

/// Gap between each pad and the collar's flat when a funnel world starts (m), as in the trials.
pub const FUNNEL_PAD_GAP_M: f64 = 0.0002;

/// Rotation of the hand about the port axis for the funnel insertions (rad), from the pose whose tcp z
/// points back at the robot (−x): the hand comes in from the side.
pub const FUNNEL_HAND_YAW_RAD: f64 = 1.5 * std::f64::consts::PI;

/// Funnel in the tcp frame when held by its collar in the trials' in-hand pose
/// (`planning::tasks::t_tcp_funnel` at [`FUNNEL_HOLD_PHI_RAD`]).
pub fn t_tcp_funnel_held() -> Isometry3<f64> {
    planning::tasks::t_tcp_funnel(FUNNEL_HOLD_PHI_RAD)
}

/// The funnel in the trials' in-hand pose at tcp pose `t_world_tcp`, and the finger travel that puts the
/// pads [`FUNNEL_PAD_GAP_M`] outside the collar (m).
pub fn funnel_held_at(t_world_tcp: &Isometry3<f64>) -> (Isometry3<f64>, f64) {
    (t_world_tcp * t_tcp_funnel_held(), scenes::objects::funnel::FUNNEL_COLLAR_RADIUS_M + FUNNEL_PAD_GAP_M)
}

/// The start of a funnel insertion: the world spec, the arm's start configuration and the tcp pose there.
pub struct FunnelInsertionStart {
    /// Robot, table, engine and the funnel in the hand, pads open around the collar.
    pub spec: WorldSpec,
    /// Arm configuration (rad).
    pub q0: [f64; 7],
    /// Tcp pose at `q0` (world; the funnel is placed in the hand from it).
    pub t_world_tcp: Isometry3<f64>,
    /// The tcp pose the start was planned for (world; `t_world_tcp` is within 0.01 mm of it).
    pub above: Isometry3<f64>,
}

/// The funnel tests' insertion start, planned for the port at its true pose + `offset` (world, m): the tip
/// on the port axis 5 mm above the rim, pointing down the axis (port z is up, the tip's z out of it), the
/// hand turned by [`FUNNEL_HAND_YAW_RAD`] about the axis (tcp z towards +y, 10° down: the port is too close
/// to the robot for a hand reaching straight out, and pointing back at the robot folds the elbow to its
/// limit), the tcp held in [`t_tcp_funnel_held`]. `place` puts the funnel in the hand: given the tcp pose,
/// it returns the funnel's world pose and the finger travel (m).
pub fn funnel_insertion_start(
    offset: Vector3<f64>,
    place: impl Fn(&Isometry3<f64>) -> (Isometry3<f64>, f64),
) -> FunnelInsertionStart {
    let system = robots::models::system();
    let t_tcp_tip = t_tcp_funnel_held() * scenes::objects::funnel::t_funnel_tip();
    let believed_port = t_world_port().translation.vector + offset;
    let tip_above = Isometry3::rotation(Vector3::z() * FUNNEL_HAND_YAW_RAD) * top_down(Vector3::zeros());
    let tip_above =
        Isometry3::from_parts((believed_port + Vector3::new(0.0, 0.0, 0.005)).into(), tip_above.rotation);
    let above = tip_above * t_tcp_tip.inverse();
    let q0 = ik(&system, &above, &Q_READY);
    let t_world_tcp = fk_tcp(&system, &q0);
    let ik_err = (t_world_tcp.translation.vector - above.translation.vector).norm();
    assert!(ik_err < 1e-5, "IK for the start pose is {:.2} mm off (q {q0:?})", ik_err * 1e3);
    let spec = funnel_in_hand_world(&system, &q0, &t_world_tcp, place);
    FunnelInsertionStart { spec, q0, t_world_tcp, above }
}

/// The funnel tests' world: the robot at `q` (tcp at `t_world_tcp`), the table, the engine and the funnel put
/// in the hand by `place` (given the tcp pose: the funnel's world pose and the finger travel, m), the pads
/// opened to that travel.
pub fn funnel_in_hand_world(
    system: &SystemModel,
    q: &[f64; 7],
    t_world_tcp: &Isometry3<f64>,
    place: impl Fn(&Isometry3<f64>) -> (Isometry3<f64>, f64),
) -> WorldSpec {
    let (t_world_funnel, travel) = place(t_world_tcp);
    let objects = vec![
        object_of_kind("table", &ObjectKind::Table, t_world_table()),
        object_of_kind("engine", &ObjectKind::Engine, t_world_engine()),
        object_of_kind("funnel", &ObjectKind::Funnel, t_world_funnel),
    ];
    let mut spec = system_world(system, Isometry3::identity(), HEAD, q, objects).unwrap();
    open_pads_around(&mut spec, travel, 0.0).unwrap();
    spec
}

/// The grasp before an insertion: the pads close at `q0` and the arm holds still for 0.3 s (the trials'
/// settle time).
pub fn funnel_grasp_plan(q0: [f64; 7]) -> ControlPlan {
    let mut hold = CartesianPlan::new(q0);
    hold.gripper(GripperAction::Close).wait(0.3);
    hold.build()
}

/// The insertion from [`funnel_insertion_start`]: straight down the port axis, 5 mm to the rim and 25 mm in,
/// at 10 mm/s, then 0.3 s still.
pub fn funnel_insert_plan(start: &FunnelInsertionStart) -> ControlPlan {
    let mut plan = CartesianPlan::new(start.q0);
    plan.move_to(Isometry3::translation(0.0, 0.0, -0.030) * start.above, 0.01).wait(0.3);
    plan.build()
}
