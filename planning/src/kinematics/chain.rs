//! A serial chain of revolute/prismatic joints from a base frame to a tip frame.
//!
//! The arm's hot loops (differential IK at every control step, IK iterations, collision Jacobians) only need
//! the joints between the arm base and the tool, so they run on this flattened chain: fixed joints are folded
//! into the constant transforms, and every call writes into caller-owned buffers (no allocation).

use nalgebra::{Isometry3, Matrix6xX, Point3, Translation3, Unit, UnitQuaternion, Vector3};

/// How a chain joint moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChainJointKind {
    /// Rotation about the axis (rad).
    Revolute,
    /// Translation along the axis (m).
    Prismatic,
}

/// One actuated joint of a [`SerialChain`].
#[derive(Clone, Debug, PartialEq)]
pub struct ChainJoint {
    /// Joint name (as in the URDF).
    pub name: String,
    /// Kind of motion.
    pub kind: ChainJointKind,
    /// Pose of this joint's frame (at zero position) in the previous chain frame (the chain base for the first
    /// joint, otherwise the child frame of the previous joint), fixed joints in between folded in.
    pub t_prev_joint: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Position limits (rad or m).
    pub lower: f64,
    /// Position limits (rad or m).
    pub upper: f64,
    /// Velocity limit (rad/s or m/s).
    pub velocity: f64,
    /// Effort limit (N·m or N).
    pub effort: f64,
    /// Index of this joint in the full tree's configuration vector, when the chain came from a tree.
    pub tree_q_index: Option<usize>,
}

/// A serial chain: `T_base_tip(q) = T_base_j1 R1(q1) T_j1_j2 R2(q2) ... Rn(qn) T_n_tip`.
///
/// Chain frame `k` (0-based) is the child frame of joint `k`. Jacobians are 6 x n with rows 0..3 the linear
/// velocity of the tip point and rows 3..6 the angular velocity, both in the base frame (the same
/// convention as `robots::kinematics::KinematicTree::jacobian`).
#[derive(Clone, Debug, PartialEq)]
pub struct SerialChain {
    /// Name of the base frame (link) the chain is expressed in.
    pub base_name: String,
    /// Name of the tip frame (link).
    pub tip_name: String,
    /// The actuated joints, base to tip.
    pub joints: Vec<ChainJoint>,
    /// Pose of the tip frame in the last joint's child frame.
    pub t_last_tip: Isometry3<f64>,
}

impl SerialChain {
    /// Builds a chain from explicit joints.
    pub fn new(
        base_name: &str,
        tip_name: &str,
        joints: Vec<ChainJoint>,
        t_last_tip: Isometry3<f64>,
    ) -> SerialChain {
        SerialChain { base_name: base_name.into(), tip_name: tip_name.into(), joints, t_last_tip }
    }

    /// Number of joints (entries of the chain's `q`).
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Joint names in `q` order.
    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Lower position limits (rad or m).
    pub fn lower(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.lower).collect()
    }

    /// Upper position limits (rad or m).
    pub fn upper(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.upper).collect()
    }

    /// Velocity limits (rad/s or m/s).
    pub fn velocity_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.velocity).collect()
    }

    /// True when every entry of `q` is finite and within its limits (inclusive, with `tol` slack).
    pub fn within_limits(&self, q: &[f64], tol: f64) -> bool {
        q.len() == self.dof()
            && self
                .joints
                .iter()
                .zip(q)
                .all(|(j, &v)| v.is_finite() && v >= j.lower - tol && v <= j.upper + tol)
    }

    /// Clamps `q` into the position limits.
    pub fn clamp(&self, q: &mut [f64]) {
        for (j, v) in self.joints.iter().zip(q.iter_mut()) {
            *v = v.clamp(j.lower, j.upper);
        }
    }

    /// Motion of joint `k` at position `value`, as the pose of its child frame in its joint frame.
    #[inline]
    fn motion(&self, k: usize, value: f64) -> Isometry3<f64> {
        let j = &self.joints[k];
        match j.kind {
            ChainJointKind::Revolute => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&j.axis, value),
            ),
            ChainJointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(j.axis.into_inner() * value),
                UnitQuaternion::identity(),
            ),
        }
    }

    /// Poses of all chain frames in the base frame (`frames[k]` = `T_base_k`) and returns `T_base_tip`.
    ///
    /// # Panics
    /// If `q` or `frames` is shorter than [`SerialChain::dof`].
    #[inline]
    pub fn frames_into(&self, q: &[f64], frames: &mut [Isometry3<f64>]) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for k in 0..self.joints.len() {
            t = t * self.joints[k].t_prev_joint * self.motion(k, q[k]);
            frames[k] = t;
        }
        t * self.t_last_tip
    }

    /// Forward kinematics: `T_base_tip(q)`.
    pub fn fk(&self, q: &[f64]) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for k in 0..self.joints.len() {
            t = t * self.joints[k].t_prev_joint * self.motion(k, q[k]);
        }
        t * self.t_last_tip
    }

    /// Joint axis of joint `k` and a point on it, in the base frame, from the chain frames.
    #[inline]
    fn axis_in_base(&self, frames: &[Isometry3<f64>], k: usize) -> (Vector3<f64>, Point3<f64>) {
        // The joint frame and the child frame share origin and axis (the motion is along/about the axis).
        let f = &frames[k];
        (f.rotation * self.joints[k].axis.into_inner(), Point3::from(f.translation.vector))
    }

    /// Geometric Jacobian (6 x n, linear rows first, base frame) of the point `p_base` rigidly attached to
    /// chain frame `frame` (joints after `frame` do not move it), from precomputed `frames`.
    ///
    /// # Panics
    /// If `jac` is not 6 x dof.
    pub fn point_jacobian_into(
        &self,
        frames: &[Isometry3<f64>],
        frame: usize,
        p_base: &Point3<f64>,
        jac: &mut Matrix6xX<f64>,
    ) {
        jac.fill(0.0);
        for k in 0..=frame.min(self.joints.len().saturating_sub(1)) {
            let (axis, origin) = self.axis_in_base(frames, k);
            match self.joints[k].kind {
                ChainJointKind::Revolute => {
                    let lin = axis.cross(&(p_base - origin));
                    jac.fixed_view_mut::<3, 1>(0, k).copy_from(&lin);
                    jac.fixed_view_mut::<3, 1>(3, k).copy_from(&axis);
                }
                ChainJointKind::Prismatic => {
                    jac.fixed_view_mut::<3, 1>(0, k).copy_from(&axis);
                }
            }
        }
    }

    /// Linear part only (3 x n, written into the first `3 * dof` entries of `out`, column-major) of the
    /// Jacobian of `p_base` attached to chain frame `frame`; used by the collision dampers.
    pub fn point_linear_jacobian(
        &self,
        frames: &[Isometry3<f64>],
        frame: usize,
        p_base: &Point3<f64>,
        out: &mut [[f64; 3]],
    ) {
        for (k, col) in out.iter_mut().enumerate().take(self.joints.len()) {
            *col = [0.0; 3];
            if k > frame {
                continue;
            }
            let (axis, origin) = self.axis_in_base(frames, k);
            let lin = match self.joints[k].kind {
                ChainJointKind::Revolute => axis.cross(&(p_base - origin)),
                ChainJointKind::Prismatic => axis,
            };
            *col = [lin.x, lin.y, lin.z];
        }
    }

    /// Tip pose and tip Jacobian (6 x n, linear rows first, base frame, at the tip origin) in one pass.
    ///
    /// # Panics
    /// If `frames` is shorter than dof or `jac` is not 6 x dof.
    pub fn fk_jacobian_into(
        &self,
        q: &[f64],
        frames: &mut [Isometry3<f64>],
        jac: &mut Matrix6xX<f64>,
    ) -> Isometry3<f64> {
        let tip = self.frames_into(q, frames);
        let p = Point3::from(tip.translation.vector);
        self.point_jacobian_into(frames, self.joints.len().saturating_sub(1), &p, jac);
        tip
    }

    /// Allocating convenience: tip pose and tip Jacobian.
    pub fn fk_jacobian(&self, q: &[f64]) -> (Isometry3<f64>, Matrix6xX<f64>) {
        let mut frames = vec![Isometry3::identity(); self.dof()];
        let mut jac = Matrix6xX::zeros(self.dof());
        let tip = self.fk_jacobian_into(q, &mut frames, &mut jac);
        (tip, jac)
    }

    /// Yoshikawa manipulability `sqrt(det(J Jᵀ))` of the tip Jacobian at `q` (0 at a singularity).
    pub fn manipulability(&self, q: &[f64]) -> f64 {
        let (_, j) = self.fk_jacobian(q);
        (j.clone() * j.transpose()).determinant().max(0.0).sqrt()
    }

    /// The chain with a fixed tool transform appended: the new tip is `T_tip_tool` in the old tip frame.
    pub fn with_tool(&self, tool_name: &str, t_tip_tool: &Isometry3<f64>) -> SerialChain {
        SerialChain {
            base_name: self.base_name.clone(),
            tip_name: tool_name.into(),
            joints: self.joints.clone(),
            t_last_tip: self.t_last_tip * t_tip_tool,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::iiwa14_reference_chain as iiwa14_chain;
    use nalgebra::Vector6;

    #[test]
    fn straight_up_at_zero() {
        let c = iiwa14_chain();
        let t = c.fk(&[0.0; 7]);
        assert!((t.translation.vector - Vector3::new(0.0, 0.0, 1.306)).norm() < 1e-9);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let c = iiwa14_chain();
        let q = [0.3, -0.7, 0.5, -1.2, 0.8, 0.9, -0.4];
        let (t0, j) = c.fk_jacobian(&q);
        let h = 1e-7;
        for k in 0..7 {
            let mut qp = q;
            qp[k] += h;
            let t1 = c.fk(&qp);
            let dp = (t1.translation.vector - t0.translation.vector) / h;
            let dr = (t1.rotation * t0.rotation.inverse()).scaled_axis() / h;
            let fd = Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
            assert!((fd - j.column(k)).norm() < 1e-5, "column {k}: fd {fd} vs {}", j.column(k));
        }
    }
}
