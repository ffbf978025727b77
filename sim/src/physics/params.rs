//! Physical and numerical parameters of the rapier world and its controllers.

use serde::{Deserialize, Serialize};

/// How the robot's moving joints are built in rapier.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RobotModel {
    /// One reduced-coordinate multibody: the joints hold exactly; each substep rebuilds the joint-space mass
    /// matrix with its Coriolis terms and LU-factors it, and each motor, limit and robot contact constraint
    /// costs solves with it. The finger coupling (2F-85 mimic joint) is rigid.
    #[default]
    Multibody,
    /// Rigid bodies linked by impulse joints (maximal coordinates): the solver holds the joints together with
    /// the contacts. Arm servos are force-based PD motors whose gains are scaled each step by the joint's
    /// inertia about its axis (everything below it, arm and gripper, with the armature of each joint added
    /// to its link about the joint axis); the mimic finger is servoed to its leader (see
    /// [`PhysicsParams::finger_sync_stiffness`]) instead of being rigidly coupled. An experiment, not a
    /// replacement: the arm tracks (flange within 1 mm) and the world tests pass, but the grasp does not
    /// hold (the cap slips millimetres at 0.2 m/s, the funnel slides in the hand), and the step is only
    /// ~0.9x the multibody's (README, physics numbers).
    ImpulseJoints,
    /// The arm's joints as impulse joints (as [`Self::ImpulseJoints`]) and the fingers as a small multibody
    /// rooted at the hand link (its free 6-DoF root plus the two finger joints, rigidly coupled as in
    /// [`Self::Multibody`]): exact finger joints and coupling, an 8-DoF mass matrix over 3 links instead of
    /// 9 DoF over 10. An experiment: every sim test but the 2.5 mm offset insertion passes (the funnel slips
    /// in the hand and lands on the rim), and the step is no faster than the multibody's.
    ImpulseArm,
}

/// How the multibody arm's joint servos are solved (joints on impulse joints always use motors).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ArmServo {
    /// The PD servo as an implicit joint-space spring and damper inside the multibody's dynamics: the
    /// stiffness and damping go on the diagonal of the joint-space mass matrix the step factors anyway
    /// (backward Euler, as MuJoCo's implicit position actuators), so the servo costs no solver rows. Gains
    /// are `(2π·arm_servo_hz)²·I` and `2ζ·2π·arm_servo_hz·I` with `I` the joint's effective inertia from the
    /// last step's factored joint-space matrix (`1 / (A⁻¹)ᵢᵢ` less the joint's own servo terms, armature
    /// included: the scaling of rapier's acceleration-based motors); a joint whose servo torque would exceed its effort
    /// limit gets the limit as an explicit torque that step instead. The targets are the plan's at the
    /// current tick, as for the motors.
    #[default]
    ImplicitSpring,
    /// rapier's acceleration-based joint motors: one constraint row per joint in every solver sweep, the
    /// torque clamped to the effort limit inside the solve.
    Motor,
}

/// Parameters of one physics world. Defaults: 1 kHz, contact tolerances at the 0.1 mm level, a stiff joint
/// servo like a position-controlled iiwa, a 2F-85 closing at 50 mm/s with 25 N grip.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhysicsParams {
    /// Step (and control) period (s).
    pub dt: f64,
    /// Gravity along world z (m/s²).
    pub gravity_z: f64,
    /// Solver substeps per step. Each substep rebuilds and factors the robot's joint-space mass matrix, the
    /// largest part of a step's cost.
    pub solver_iterations: usize,
    /// One Coulomb friction cone per contact point (otherwise rapier's cheaper one-per-manifold + twist).
    /// rapier applies the choice to contacts between two rigid bodies only: contacts with the multibody robot
    /// (its pads, fingers and links) always use one cone per point, so the grasp itself does not depend on it.
    pub coulomb_friction: bool,
    /// Let rapier reuse contact manifolds between steps while bodies barely move (faster; anchors go stale).
    pub contact_recycling: bool,
    /// Projected Gauss-Seidel sweeps per substep.
    pub pgs_iterations: usize,
    /// Penetration the solver leaves uncorrected (m); small so millimetre clearances stay real.
    pub allowed_penetration_m: f64,
    /// Distance at which contacts are predicted before touching (m).
    pub contact_prediction_m: f64,
    /// Natural frequency of the contact constraints (Hz); rapier's default (30 Hz, ζ = 10) lets a 60 N squeeze
    /// push a 30 g cap millimetres into the pads, so contacts here are far stiffer.
    pub contact_hz: f64,
    /// Damping ratio of the contact constraints.
    pub contact_damping_ratio: f64,
    /// Joint servo bandwidth (Hz): the stiffness of the arm's joint PD (per unit joint inertia).
    pub arm_servo_hz: f64,
    /// Joint servo damping ratio.
    pub arm_damping_ratio: f64,
    /// Reflected rotor inertia added to each arm joint (kg·m²), as on a geared industrial arm.
    pub arm_armature: f64,
    /// Exact gravity compensation of the arm links (the controller knows the link masses); payloads are not
    /// compensated.
    pub gravity_compensation: bool,
    /// Squeeze force of each finger pad on a grasped object (N); the 2F-85 gives 20..235 N.
    pub grip_force_n: f64,
    /// Finger speed (m/s, each finger); the 2F-85 gives 0.02..0.15 m/s.
    pub finger_speed_mps: f64,
    /// Friction coefficient of the finger pads (silicone-like, 0.7..1.0).
    pub pad_friction: f64,
    /// Friction coefficient of the other robot surfaces.
    pub robot_friction: f64,
    /// Friction of the floor.
    pub floor_friction: f64,
    /// Let objects at rest sleep (rapier islands: a resting object, or a pile of them on the fixed table, is
    /// left out of the solver until a contact or a joint with an awake body wakes it). The robot never
    /// sleeps, so anything it touches is awake. Thresholds below.
    pub sleeping: bool,
    /// Speed of an object's centre of mass under which it may sleep (m/s).
    pub sleep_linear_mps: f64,
    /// Angular speed under which an object may sleep (rad/s).
    pub sleep_angular_rps: f64,
    /// Time below both thresholds before an object sleeps (s).
    pub sleep_after_s: f64,
    /// Hand a joint's limit to the solver only while the joint is near it (within [`LIMIT_MARGIN_RAD`] /
    /// [`LIMIT_MARGIN_M`] plus [`LIMIT_LOOKAHEAD_STEPS`] steps at its current speed). Far from its limits a
    /// rapier limit constraint has zero impulse bounds and does nothing but cost a mass-matrix solve and
    /// solver sweeps, so the motion is the same bit for bit (`physics_world` tests it); off: every limit is
    /// always in the solver.
    #[serde(default = "yes")]
    pub limits_near_only: bool,
    /// How the robot's joints are built (multibody or impulse joints).
    #[serde(default)]
    pub robot_model: RobotModel,
    /// How the multibody arm's servos are solved.
    #[serde(default)]
    pub arm_servo: ArmServo,
    /// [`RobotModel::ImpulseJoints`] only: stiffness of the servo that keeps each finger at the mean of the
    /// two fingers' travel (N/m), standing in for the 2F-85's linkage; the finger force stays limited to
    /// [`Self::grip_force_n`]. With [`FINGER_SYNC_DAMPING`] a stalled finger stops the other within
    /// 2 x damping x speed / stiffness (0.1 mm at the defaults).
    #[serde(default = "finger_sync_stiffness")]
    pub finger_sync_stiffness: f64,
    /// [`RobotModel::Multibody`] only: weld the two fingers into the hand while the gripper is commanded open,
    /// they rest at the open stop and nothing touches them (the open servo pins them there, so the reduction
    /// is exact to solver tolerance), taking their two links and DoFs out of the multibody; they are rebuilt
    /// at their welded travel on a Close command or a contact on a finger, as rapier wakes a sleeping body.
    /// A grasp is never welded: a closed or closing gripper keeps its fingers.
    #[serde(default = "yes")]
    pub finger_sleep: bool,
}

fn finger_sync_stiffness() -> f64 {
    1.0e7
}

/// Damping of each finger's servo under [`RobotModel::ImpulseJoints`] (N·s/m): the speed servo of the
/// closing and opening motion, stiff enough that a stalled finger's force saturates at the grip force.
pub const FINGER_SYNC_DAMPING: f64 = 1.0e4;

fn yes() -> bool {
    true
}

/// Distance to a revolute joint's limit under which the limit is in the solver (rad), see
/// [`PhysicsParams::limits_near_only`].
pub const LIMIT_MARGIN_RAD: f64 = 0.02;
/// Distance to a prismatic joint's limit under which the limit is in the solver (m).
pub const LIMIT_MARGIN_M: f64 = 0.002;
/// Steps of travel at the joint's current speed added to the limit margin.
pub const LIMIT_LOOKAHEAD_STEPS: f64 = 4.0;

impl Default for PhysicsParams {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            gravity_z: -9.81,
            // 1 substep x 16 sweeps (was 2 x 8, before that 4 x 4): the same 16 PGS sweeps a step with one
            // mass-matrix rebuild and factorisation instead of two. `dsr bench physics` (full scene), the
            // configs alternated over 5 rounds of 3 runs: 1 x 16 takes 0.52x the step of 2 x 8 (0.45-0.78);
            // 1 x 12 (0.58x) and 1 x 8 (0.54x) are no faster within the noise, since sweeps are cheap next to
            // the rebuilds. With the funnel started clear of the hand (4b91d0b) every physics test passes at
            // 1 x 16, 1 x 12 and 1 x 8 (flange < 1 mm, settle, cap grasp / 6 mm miss and slip, insertion at
            // the true pose and 2.5 mm / rim at 4 mm, determinism), and the oracle trials (`dsr trial --task
            // both -n 20 --seed 1`) have the same outcomes as at 2 x 8: 20/20 grasps, 20/20 insertions, funnel
            // motion in the hand <= 0.48 mm (0.39 at 2 x 8). Near the success boundary outcomes differ (3 and
            // 3.5 mm offset insertions, seeds 1-6: 4/6 and 0/6 here, 2/6 and 1/6 at 2 x 8; 4 mm offset grasps
            // 0/6 at both); the 1 x 16 that "let the 4 mm funnel past the rim" came from the old start inside
            // the gripper base. Seeds 21-40 (insert only): 20/20 at both. 1 x 12 and 1 x 8 pass the physics
            // tests but not the oracle trials (0/20 and 3/20 insertions: the funnel slides out of the hand
            // while carried), so do not lower the sweeps at one substep without rerunning the trials.
            solver_iterations: 1,
            pgs_iterations: 16,
            coulomb_friction: true,
            contact_recycling: false,
            allowed_penetration_m: 1e-4,
            contact_prediction_m: 1e-3,
            contact_hz: 1000.0,
            contact_damping_ratio: 1.0,
            arm_servo_hz: 80.0,
            arm_damping_ratio: 1.0,
            arm_armature: 0.05,
            gravity_compensation: true,
            grip_force_n: 25.0,
            finger_speed_mps: 0.05,
            pad_friction: 0.9,
            robot_friction: 0.5,
            floor_friction: 0.8,
            sleeping: true,
            // Far below rapier's game defaults (0.05 m/s, 0.5 rad/s): a slowly sliding object must not freeze.
            sleep_linear_mps: 1e-3,
            sleep_angular_rps: 1e-2,
            sleep_after_s: 0.2,
            limits_near_only: true,
            robot_model: RobotModel::Multibody,
            arm_servo: ArmServo::ImplicitSpring,
            finger_sync_stiffness: finger_sync_stiffness(),
            finger_sleep: true,
        }
    }
}

impl PhysicsParams {
    /// Checks ranges; the message names the field.
    pub fn validate(&self) -> Result<(), super::PhysicsError> {
        let bad =
            |field: &str, v: f64| super::PhysicsError::Plan { message: format!("params.{field} = {v}") };
        if !(self.dt > 0.0 && self.dt <= 0.01) {
            return Err(bad("dt", self.dt));
        }
        if !(self.grip_force_n > 0.0 && self.grip_force_n <= 235.0) {
            return Err(bad("grip_force_n (2F-85: up to 235 N)", self.grip_force_n));
        }
        if !(self.finger_speed_mps >= 0.02 && self.finger_speed_mps <= 0.15) {
            return Err(bad("finger_speed_mps (2F-85: 0.02..0.15)", self.finger_speed_mps));
        }
        if !(self.sleep_linear_mps >= 0.0 && self.sleep_angular_rps >= 0.0 && self.sleep_after_s >= 0.0) {
            return Err(bad("sleep_linear_mps / sleep_angular_rps / sleep_after_s (must be >= 0)", f64::NAN));
        }
        if self.solver_iterations == 0 {
            return Err(bad("solver_iterations", 0.0));
        }
        if !(self.finger_sync_stiffness > 0.0 && self.finger_sync_stiffness.is_finite()) {
            return Err(bad("finger_sync_stiffness", self.finger_sync_stiffness));
        }
        if self.pgs_iterations == 0 {
            return Err(bad("pgs_iterations", 0.0));
        }
        Ok(())
    }
}
