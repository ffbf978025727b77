//! The arm's collision bodies, attached to the frames of its [`SerialChain`].

use nalgebra::Isometry3;
use parry3d_f64::shape::SharedShape;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robots::KinematicTree;

use super::convert::{to_pose, urdf_shape};
use crate::error::PlanningError;
use crate::kinematics::SerialChain;

/// Self pairs need bodies at least this many chain frames apart. Neighbours two joints apart (link 5 and
/// link 7, the flange and link 5) are held apart by the housing of the joint between them, while their
/// conservative capsules come within a centimetre of each other in ordinary postures.
pub const MIN_FRAME_GAP: i64 = 3;

/// Which frame a body moves with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyFrame {
    /// Fixed in the chain base frame (arm base, torso, head at their given positions).
    Base,
    /// Rigidly attached to chain frame `k` (the child frame of the chain's joint `k`).
    Chain(usize),
}

impl BodyFrame {
    /// Position along the chain: −1 for the base, `k` for chain frame `k`.
    pub fn order(&self) -> i64 {
        match self {
            BodyFrame::Base => -1,
            BodyFrame::Chain(k) => *k as i64,
        }
    }
}

/// One collision shape of the robot.
#[derive(Clone)]
pub struct RobotBody {
    /// Link (or held object) name, for reports.
    pub name: String,
    /// Frame it moves with.
    pub frame: BodyFrame,
    /// Pose of the parry shape in that frame (chain frame `k`, or the chain base).
    pub t_frame_shape: Isometry3<f64>,
    /// The shape.
    pub shape: SharedShape,
    /// Radius of a sphere around the shape origin that contains it (m), for culling.
    pub bounding_radius: f64,
    /// Centre of that sphere in the shape frame.
    pub bounding_centre: nalgebra::Point3<f64>,
}

impl std::fmt::Debug for RobotBody {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotBody").field("name", &self.name).field("frame", &self.frame).finish()
    }
}

impl RobotBody {
    /// A body from a parry shape.
    pub fn new(name: &str, frame: BodyFrame, t_frame_shape: Isometry3<f64>, shape: SharedShape) -> RobotBody {
        let bs = shape.compute_local_bounding_sphere();
        RobotBody {
            name: name.into(),
            frame,
            t_frame_shape,
            bounding_radius: bs.radius,
            bounding_centre: nalgebra::Point3::new(bs.center.x, bs.center.y, bs.center.z),
            shape,
        }
    }
}

/// The robot's bodies plus the self-collision pairs worth checking.
#[derive(Clone, Debug)]
pub struct RobotCollisionModel {
    /// All bodies.
    pub bodies: Vec<RobotBody>,
    /// Index pairs `(a, b)`, `a < b`, checked for self-collision: at least [`MIN_FRAME_GAP`] chain frames apart,
    /// and not in contact at (nearly) every configuration.
    pub self_pairs: Vec<(usize, usize)>,
}

impl RobotCollisionModel {
    /// Bodies of every link of `tree` with collision geometry, attached to the chain frames of `chain`
    /// (which must have been extracted from `tree`). Links not below a chain joint (torso, head, arm base)
    /// are fixed in the base frame; joints that are not in the chain (head, gripper) stay at their values in
    /// `q_tree`. Self-collision pairs are then chosen with [`RobotCollisionModel::select_self_pairs`].
    ///
    /// # Errors
    /// [`PlanningError::Shape`] for unsupported geometry; [`PlanningError::Dimension`] if `q_tree` has the
    /// wrong length; [`PlanningError::UnknownLink`] if the chain base is not in the tree.
    pub fn from_tree(
        tree: &KinematicTree,
        chain: &SerialChain,
        q_tree: &[f64],
    ) -> Result<RobotCollisionModel, PlanningError> {
        if q_tree.len() != tree.num_positions() {
            return Err(PlanningError::Dimension {
                what: "tree configuration".into(),
                expected: tree.num_positions(),
                got: q_tree.len(),
            });
        }
        let base = tree.link_id(&chain.base_name).ok_or_else(|| PlanningError::UnknownLink {
            model: tree.name().into(),
            link: chain.base_name.clone(),
        })?;
        let poses = tree.link_poses(q_tree);
        let t_base_root = poses[base.0].inverse();
        let q_arm: Vec<f64> =
            chain.joints.iter().map(|j| j.tree_q_index.map(|i| q_tree[i]).unwrap_or(0.0)).collect();
        let mut frames = vec![Isometry3::identity(); chain.dof()];
        chain.frames_into(&q_arm, &mut frames);
        let mut bodies = Vec::new();
        for (li, link) in tree.links().iter().enumerate() {
            if link.collisions.is_empty() {
                continue;
            }
            // The nearest chain joint above this link decides the frame.
            let mut frame = BodyFrame::Base;
            let mut l = li;
            while let Some(j) = tree.links()[l].parent_joint {
                let joint = &tree.joints()[j];
                if let Some(k) = chain.joints.iter().position(|c| c.name == joint.name) {
                    frame = BodyFrame::Chain(k);
                    break;
                }
                l = joint.parent.0;
            }
            let t_base_link = t_base_root * poses[li];
            let t_frame_link = match frame {
                BodyFrame::Base => t_base_link,
                BodyFrame::Chain(k) => frames[k].inverse() * t_base_link,
            };
            for (gi, g) in link.collisions.iter().enumerate() {
                let name = if link.collisions.len() == 1 {
                    link.name.clone()
                } else {
                    format!("{}#{gi}", link.name)
                };
                let (shape, fix) = urdf_shape(&name, &g.shape)?;
                bodies.push(RobotBody::new(&name, frame, t_frame_link * g.t_link_geometry * fix, shape));
            }
        }
        let mut model = RobotCollisionModel { bodies, self_pairs: Vec::new() };
        model.select_self_pairs(chain, 200, 0.95, 7);
        Ok(model)
    }

    /// Adds a body (e.g. a held object) and re-selects the self pairs with the same rule.
    pub fn add_body(&mut self, chain: &SerialChain, body: RobotBody) {
        self.bodies.push(body);
        self.select_self_pairs(chain, 200, 0.95, 7);
    }

    /// Pose of body `i` in the chain base frame, given the chain frames.
    #[inline]
    pub fn body_pose(&self, i: usize, frames: &[Isometry3<f64>]) -> Isometry3<f64> {
        let b = &self.bodies[i];
        match b.frame {
            BodyFrame::Base => b.t_frame_shape,
            BodyFrame::Chain(k) => frames[k] * b.t_frame_shape,
        }
    }

    /// Chooses self-collision pairs: bodies whose frames are at least [`MIN_FRAME_GAP`] apart, minus pairs in contact
    /// in at least `always_fraction` of `samples` seeded random configurations (they touch by design, like
    /// an SRDF's "always in collision" list).
    pub fn select_self_pairs(
        &mut self,
        chain: &SerialChain,
        samples: usize,
        always_fraction: f64,
        seed: u64,
    ) {
        let n = self.bodies.len();
        let mut candidates = Vec::new();
        for a in 0..n {
            for b in a + 1..n {
                let (fa, fb) = (self.bodies[a].frame, self.bodies[b].frame);
                if (fa.order() - fb.order()).abs() >= MIN_FRAME_GAP {
                    candidates.push((a, b));
                }
            }
        }
        let mut hits = vec![0usize; candidates.len()];
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut frames = vec![Isometry3::identity(); chain.dof()];
        let mut q = vec![0.0; chain.dof()];
        for _ in 0..samples {
            for (k, j) in chain.joints.iter().enumerate() {
                q[k] = rng.random_range(j.lower..=j.upper);
            }
            chain.frames_into(&q, &mut frames);
            for (c, &(a, b)) in candidates.iter().enumerate() {
                let pa = to_pose(&self.body_pose(a, &frames));
                let pb = to_pose(&self.body_pose(b, &frames));
                if parry3d_f64::query::intersection_test(
                    &pa,
                    &*self.bodies[a].shape,
                    &pb,
                    &*self.bodies[b].shape,
                )
                .map(|r| r.intersecting)
                .unwrap_or(false)
                {
                    hits[c] += 1;
                }
            }
        }
        let limit = (always_fraction * samples as f64).ceil() as usize;
        self.self_pairs = candidates
            .into_iter()
            .zip(hits)
            .filter(|&(_, h)| samples == 0 || h < limit)
            .map(|(p, _)| p)
            .collect();
    }
}
