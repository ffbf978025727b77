//! Forward kinematics: poses of links in the root frame.

use nalgebra::Isometry3;

use super::tree::{KinematicTree, LinkId};

impl KinematicTree {
    /// `T_root_link` for every link at configuration `q`, indexed by `LinkId.0`. Mimic joints follow their
    /// leader (`multiplier * q[leader] + offset`).
    ///
    /// # Panics
    /// If `q.len() != self.num_positions()`.
    pub fn link_poses(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut out = Vec::with_capacity(self.links.len());
        self.link_poses_into(q, &mut out);
        out
    }

    /// Like [`KinematicTree::link_poses`] but reuses `out` (cleared first), so a loop does not allocate.
    ///
    /// # Panics
    /// If `q.len() != self.num_positions()`.
    pub fn link_poses_into(&self, q: &[f64], out: &mut Vec<Isometry3<f64>>) {
        self.assert_q_len(q);
        out.clear();
        // Parents precede children, so one pass suffices.
        for link in &self.links {
            let pose = match link.parent_joint {
                None => Isometry3::identity(),
                Some(j) => {
                    let joint = &self.joints[j];
                    out[joint.parent.0] * joint.t_parent_child(joint.position(q))
                }
            };
            out.push(pose);
        }
    }

    /// `T_root_link` of one link at configuration `q` (walks only the link's chain, no allocation).
    ///
    /// # Panics
    /// If `q.len() != self.num_positions()` or `link` is not in this tree.
    pub fn link_pose(&self, q: &[f64], link: LinkId) -> Isometry3<f64> {
        self.assert_q_len(q);
        self.chain_pose(q, link)
    }

    /// Pose of `to` in the frame of `from`: `T_from_to = T_root_from^-1 * T_root_to`.
    ///
    /// # Panics
    /// If `q.len() != self.num_positions()` or a link is not in this tree.
    pub fn relative_pose(&self, q: &[f64], from: LinkId, to: LinkId) -> Isometry3<f64> {
        self.link_pose(q, from).inv_mul(&self.link_pose(q, to))
    }

    fn chain_pose(&self, q: &[f64], link: LinkId) -> Isometry3<f64> {
        // Walk towards the root accumulating from the right: T = T_parent_child * T so far.
        let mut pose = Isometry3::identity();
        let mut current = link.0;
        while let Some(j) = self.links[current].parent_joint {
            let joint = &self.joints[j];
            pose = joint.t_parent_child(joint.position(q)) * pose;
            current = joint.parent.0;
        }
        pose
    }
}
