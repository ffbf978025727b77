//! The iiwa14 + 2F-85 on its torso as planning sees it: the system tree, the arm chain to the TCP and to the
//! flange, where the chain base sits in the world, and the collision bodies.

use nalgebra::Isometry3;
use robots::models::{self, names, SystemModel};
use robots::KinematicTree;

use crate::collision::RobotCollisionModel;
use crate::error::PlanningError;
use crate::kinematics::SerialChain;

/// A planning model of the robot at one head and gripper setting (the arm joints are the only variables).
#[derive(Clone, Debug)]
pub struct Arm {
    /// The full system tree (torso, head, arm, gripper).
    pub tree: KinematicTree,
    /// `iiwa_link_0` → `tcp` (the point between the pads, z along the approach).
    pub chain_tcp: SerialChain,
    /// `iiwa_link_0` → `iiwa_flange`.
    pub chain_flange: SerialChain,
    /// `T_world_armbase`: `iiwa_link_0` in the world.
    pub t_world_base: Isometry3<f64>,
    /// `T_world_torso`: the torso base in the world (scene `[robot] base_pose`).
    pub t_world_torso: Isometry3<f64>,
    /// The full tree configuration used for the non-arm joints (head, gripper); arm entries are ignored.
    pub q_tree: Vec<f64>,
    /// Collision bodies on the TCP chain's frames.
    pub collision: RobotCollisionModel,
}

impl Arm {
    /// The standard system with the torso at `t_world_torso`, the head at `[pan, tilt]` (rad) and the gripper
    /// opened to `gripper_opening_m` (m between the pads).
    ///
    /// # Errors
    /// Propagates chain or collision-model errors (none for the embedded models).
    pub fn iiwa(
        t_world_torso: Isometry3<f64>,
        head: [f64; 2],
        gripper_opening_m: f64,
    ) -> Result<Arm, PlanningError> {
        let sys = models::system();
        let chain_tcp = SerialChain::from_tree(&sys.tree, names::ARM_BASE, names::TCP)?;
        let chain_flange = SerialChain::from_tree(&sys.tree, names::ARM_BASE, names::FLANGE)?;
        let q_tree = SystemModel::compose_q(head, &[0.0; 7], gripper_opening_m);
        let base = sys.tree.link_id(names::ARM_BASE).ok_or_else(|| PlanningError::UnknownLink {
            model: sys.tree.name().into(),
            link: names::ARM_BASE.into(),
        })?;
        let t_world_base = t_world_torso * sys.tree.link_pose(&q_tree, base);
        let collision = RobotCollisionModel::from_tree(&sys.tree, &chain_tcp, &q_tree)?;
        Ok(Arm { tree: sys.tree, chain_tcp, chain_flange, t_world_base, t_world_torso, q_tree, collision })
    }

    /// The full tree configuration for arm joints `q_arm` (head and gripper as set).
    pub fn tree_q(&self, q_arm: &[f64]) -> Vec<f64> {
        let mut q = self.q_tree.clone();
        for (j, &v) in self.chain_tcp.joints.iter().zip(q_arm) {
            if let Some(i) = j.tree_q_index {
                q[i] = v;
            }
        }
        q
    }

    /// `T_world_tcp` at `q_arm`.
    pub fn world_tcp(&self, q_arm: &[f64]) -> Isometry3<f64> {
        self.t_world_base * self.chain_tcp.fk(q_arm)
    }
}

/// A comfortable arm posture above the table (elbow up, tool pointing down), rad.
pub const Q_READY: [f64; 7] = [0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0];
