//! Geometric Jacobians of points rigidly attached to links.

use nalgebra::{Matrix6xX, Point3, Vector3};

use super::tree::{JointKind, KinematicTree, LinkId};

impl KinematicTree {
    /// Geometric Jacobian of the point `p_link` (in the frame of `link`, rigidly attached to it), expressed in
    /// the root frame: `[v; ω] = J q̇`, a 6 x `num_positions` matrix with rows 0..3 the point's linear
    /// velocity (m/s) and rows 3..6 the link's angular velocity (rad/s). Columns of joints not on the path
    /// from the root to `link` are zero; mimic joints add `multiplier` times their own column to their
    /// leader's.
    ///
    /// # Panics
    /// If `q.len() != self.num_positions()` or `link` is not in this tree.
    pub fn jacobian(&self, q: &[f64], link: LinkId, p_link: &Point3<f64>) -> Matrix6xX<f64> {
        let mut jac = Matrix6xX::zeros(self.num_positions());
        self.jacobian_into(q, link, p_link, &mut jac);
        jac
    }

    /// Like [`KinematicTree::jacobian`] but writes into `jac` (overwritten), so a loop does not allocate.
    ///
    /// # Panics
    /// If `q.len() != self.num_positions()`, `jac` does not have `num_positions` columns, or `link` is not
    /// in this tree.
    pub fn jacobian_into(&self, q: &[f64], link: LinkId, p_link: &Point3<f64>, jac: &mut Matrix6xX<f64>) {
        self.assert_q_len(q);
        assert_eq!(
            jac.ncols(),
            self.num_positions(),
            "jacobian_into: output has the wrong number of columns"
        );
        jac.fill(0.0);
        // Walk from the link to the root. `t_child_link` is the pose of `link` in the current joint's child
        // frame, whose origin lies on the joint axis; columns are built in the link frame and rotated into
        // the root frame at the end, once T_root_link is known.
        let mut t_child_link = nalgebra::Isometry3::identity();
        let mut current = link.0;
        while let Some(j) = self.links[current].parent_joint {
            let joint = &self.joints[j];
            let value = joint.position(q);
            let (column, scale) = match (joint.q_index, &joint.mimic) {
                (Some(i), _) => (Some(i), 1.0),
                (None, Some(m)) => (Some(m.leader_q), m.multiplier),
                (None, None) => (None, 0.0),
            };
            if let Some(c) = column {
                let r_link_child = t_child_link.rotation.inverse();
                let axis: Vector3<f64> = joint.axis.into_inner();
                let (lin, ang) = match joint.kind {
                    JointKind::Revolute => {
                        let p_child = t_child_link * p_link;
                        (r_link_child * axis.cross(&p_child.coords), r_link_child * axis)
                    }
                    JointKind::Prismatic => (r_link_child * axis, Vector3::zeros()),
                    JointKind::Fixed => (Vector3::zeros(), Vector3::zeros()),
                };
                let mut col = jac.column_mut(c);
                col.fixed_rows_mut::<3>(0).axpy(scale, &lin, 1.0);
                col.fixed_rows_mut::<3>(3).axpy(scale, &ang, 1.0);
            }
            t_child_link = joint.t_parent_child(value) * t_child_link;
            current = joint.parent.0;
        }
        let r_root_link = t_child_link.rotation.to_rotation_matrix();
        for mut col in jac.column_iter_mut() {
            let lin = r_root_link * col.fixed_rows::<3>(0).into_owned();
            let ang = r_root_link * col.fixed_rows::<3>(3).into_owned();
            col.fixed_rows_mut::<3>(0).copy_from(&lin);
            col.fixed_rows_mut::<3>(3).copy_from(&ang);
        }
    }
}
