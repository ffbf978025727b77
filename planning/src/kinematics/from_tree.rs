//! Extraction of a [`SerialChain`] from a robot's kinematic tree.

use nalgebra::Isometry3;
use robots::{JointKind, KinematicTree};

use super::chain::{ChainJoint, ChainJointKind, SerialChain};
use crate::error::PlanningError;

impl SerialChain {
    /// The chain of joints from link `base` down to link `tip` of `tree`. Fixed joints are folded into the
    /// constant transforms; each actuated joint keeps its name, limits and index in the tree's `q`.
    ///
    /// # Errors
    /// [`PlanningError::UnknownLink`] for a missing link, [`PlanningError::NotAChain`] if `tip` is not below
    /// `base`, [`PlanningError::MimicInChain`] if a mimic joint lies between them.
    pub fn from_tree(tree: &KinematicTree, base: &str, tip: &str) -> Result<SerialChain, PlanningError> {
        let unknown =
            |link: &str| PlanningError::UnknownLink { model: tree.name().into(), link: link.into() };
        let base_id = tree.link_id(base).ok_or_else(|| unknown(base))?;
        let tip_id = tree.link_id(tip).ok_or_else(|| unknown(tip))?;
        // Walk up from the tip, collecting joint indices until the base.
        let mut path = Vec::new();
        let mut link = tip_id;
        while link != base_id {
            let j = tree.link(link).parent_joint.ok_or_else(|| PlanningError::NotAChain {
                model: tree.name().into(),
                base: base.into(),
                tip: tip.into(),
            })?;
            path.push(j);
            link = tree.joints()[j].parent;
        }
        path.reverse();
        let mut joints = Vec::new();
        let mut pending = Isometry3::identity();
        for &j in &path {
            let joint = &tree.joints()[j];
            if joint.mimic.is_some() {
                return Err(PlanningError::MimicInChain {
                    model: tree.name().into(),
                    joint: joint.name.clone(),
                });
            }
            let kind = match joint.kind {
                JointKind::Fixed => {
                    pending *= joint.t_parent_joint;
                    continue;
                }
                JointKind::Revolute => ChainJointKind::Revolute,
                JointKind::Prismatic => ChainJointKind::Prismatic,
            };
            joints.push(ChainJoint {
                name: joint.name.clone(),
                kind,
                t_prev_joint: pending * joint.t_parent_joint,
                axis: joint.axis,
                lower: joint.limits.lower,
                upper: joint.limits.upper,
                velocity: joint.limits.velocity,
                effort: joint.limits.effort,
                tree_q_index: joint.q_index,
            });
            pending = Isometry3::identity();
        }
        Ok(SerialChain::new(base, tip, joints, pending))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robots::models::{self, names};

    #[test]
    fn iiwa_chain_matches_tree_fk_and_jacobian() {
        let sys = models::system();
        let chain = SerialChain::from_tree(&sys.tree, names::ARM_BASE, names::TCP).unwrap();
        assert_eq!(chain.dof(), 7);
        assert_eq!(chain.joint_names(), names::JOINTS_ARM.map(String::from).to_vec());
        let arm = [0.4, -0.6, 0.3, -1.3, 0.7, 1.1, -0.5];
        let q = models::SystemModel::compose_q([0.2, -0.5], &arm, 0.04);
        let base = sys.tree.link_id(names::ARM_BASE).unwrap();
        let tcp = sys.tree.link_id(names::TCP).unwrap();
        let t_base_tcp = sys.tree.relative_pose(&q, base, tcp);
        let t = chain.fk(&arm);
        assert!((t.translation.vector - t_base_tcp.translation.vector).norm() < 1e-12);
        assert!(t.rotation.angle_to(&t_base_tcp.rotation) < 1e-12);
        // Jacobian: the tree's is in the root frame; rotate the chain's into it.
        let j_tree = sys.tree.jacobian(&q, tcp, &nalgebra::Point3::origin());
        let (_, j) = chain.fk_jacobian(&arm);
        let r = sys.tree.link_pose(&q, base).rotation.to_rotation_matrix();
        for (k, qi) in models::SystemModel::arm_joint_range().enumerate() {
            let lin = r * j.fixed_view::<3, 1>(0, k);
            let ang = r * j.fixed_view::<3, 1>(3, k);
            assert!((lin - j_tree.fixed_view::<3, 1>(0, qi)).norm() < 1e-12);
            assert!((ang - j_tree.fixed_view::<3, 1>(3, qi)).norm() < 1e-12);
        }
    }

    #[test]
    fn bad_links_are_errors() {
        let sys = models::system();
        assert!(matches!(
            SerialChain::from_tree(&sys.tree, "nope", names::TCP),
            Err(PlanningError::UnknownLink { .. })
        ));
        assert!(matches!(
            SerialChain::from_tree(&sys.tree, names::TCP, names::ARM_BASE),
            Err(PlanningError::NotAChain { .. })
        ));
    }
}
