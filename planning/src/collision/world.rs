//! Obstacles plus the robot: pairwise distances with witness points, and the distance rows of the
//! differential-IK velocity dampers.

use std::collections::HashSet;

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d_f64::query::{self, ClosestPoints};
use parry3d_f64::shape::{Shape, SharedShape};

use super::convert::{to_point, to_pose, to_vector};
use super::robot::{BodyFrame, RobotCollisionModel};
use crate::diffik::DistanceRows;
use crate::kinematics::SerialChain;

/// A static obstacle.
#[derive(Clone)]
pub struct Obstacle {
    /// Name (scene object name), for reports and allowed-contact lists.
    pub name: String,
    /// Pose of the shape in the chain base frame.
    pub t_base_shape: Isometry3<f64>,
    /// The shape.
    pub shape: SharedShape,
    aabb_min: Point3<f64>,
    aabb_max: Point3<f64>,
}

impl std::fmt::Debug for Obstacle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Obstacle").field("name", &self.name).finish()
    }
}

/// Which two things a distance is between.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairKind {
    /// Robot body `body` and obstacle `obstacle` (indices into the world's lists).
    Environment {
        /// Robot body index.
        body: usize,
        /// Obstacle index.
        obstacle: usize,
    },
    /// Two robot bodies.
    SelfCollision {
        /// First body index.
        a: usize,
        /// Second body index.
        b: usize,
    },
}

/// Distance between a pair, with witness points (chain base frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairDistance {
    /// The pair.
    pub kind: PairKind,
    /// Signed distance (m): negative is penetration depth.
    pub distance: f64,
    /// Witness point on the robot body (the first body of a self pair), base frame.
    pub point_a: Point3<f64>,
    /// Witness point on the obstacle (or second body), base frame.
    pub point_b: Point3<f64>,
    /// Unit direction in which moving `point_a` increases the distance (from b towards a), base frame.
    pub normal: Vector3<f64>,
}

/// Robot bodies and obstacles in the chain base frame.
#[derive(Clone, Debug)]
pub struct CollisionWorld {
    /// The robot's bodies and self pairs.
    pub robot: RobotCollisionModel,
    /// Static obstacles.
    pub obstacles: Vec<Obstacle>,
    /// `T_world_base`: the chain base in the world (obstacles given in the world are moved into the base frame).
    pub t_world_base: Isometry3<f64>,
    allowed: HashSet<(usize, usize)>,
    poses: Vec<Isometry3<f64>>,
    centres: Vec<Point3<f64>>,
    pairs: Vec<PairDistance>,
    jac_a: Vec<[f64; 3]>,
    jac_b: Vec<[f64; 3]>,
    grad: Vec<f64>,
}

/// Signed distance, witness point on a, witness point on b, unit normal from b to a.
type Witness = (f64, Point3<f64>, Point3<f64>, Vector3<f64>);

fn signed_distance(
    pa: &Isometry3<f64>,
    a: &dyn Shape,
    pb: &Isometry3<f64>,
    b: &dyn Shape,
    max_distance: f64,
) -> Option<Witness> {
    let (ppa, ppb) = (to_pose(pa), to_pose(pb));
    match query::closest_points(&ppa, a, &ppb, b, max_distance).ok()? {
        ClosestPoints::WithinMargin(p1, p2) => {
            let (p1, p2) = (to_point(p1), to_point(p2));
            let d = (p1 - p2).norm();
            if d > 1e-9 {
                return Some((d, p1, p2, (p1 - p2) / d));
            }
            penetration(&ppa, a, &ppb, b)
        }
        ClosestPoints::Intersecting => penetration(&ppa, a, &ppb, b),
        ClosestPoints::Disjoint => None,
    }
}

fn penetration(
    pa: &parry3d_f64::math::Pose,
    a: &dyn Shape,
    pb: &parry3d_f64::math::Pose,
    b: &dyn Shape,
) -> Option<Witness> {
    let c = query::contact(pa, a, pb, b, 0.0).ok()??;
    // normal1 points out of shape a towards b: moving a against it separates them.
    Some((c.dist.min(0.0), to_point(c.point1), to_point(c.point2), -to_vector(c.normal1)))
}

impl CollisionWorld {
    /// A world with the robot only; `t_world_base` places the chain base in the world.
    pub fn new(robot: RobotCollisionModel, t_world_base: Isometry3<f64>) -> CollisionWorld {
        CollisionWorld {
            robot,
            obstacles: Vec::new(),
            t_world_base,
            allowed: HashSet::new(),
            poses: Vec::new(),
            centres: Vec::new(),
            pairs: Vec::new(),
            jac_a: Vec::new(),
            jac_b: Vec::new(),
            grad: Vec::new(),
        }
    }

    /// Adds an obstacle whose shape frame is at `t_world_shape`; returns its index.
    pub fn add_obstacle(&mut self, name: &str, t_world_shape: &Isometry3<f64>, shape: SharedShape) -> usize {
        let t_base_shape = self.t_world_base.inverse() * t_world_shape;
        let aabb = shape.compute_aabb(&to_pose(&t_base_shape));
        self.obstacles.push(Obstacle {
            name: name.into(),
            t_base_shape,
            shape,
            aabb_min: to_point(aabb.mins),
            aabb_max: to_point(aabb.maxs),
        });
        self.obstacles.len() - 1
    }

    /// Index of an obstacle by name.
    pub fn obstacle_index(&self, name: &str) -> Option<usize> {
        self.obstacles.iter().position(|o| o.name == name)
    }

    /// Lets robot bodies whose names start with `body_prefix` touch obstacle `obstacle` (an intended
    /// contact, such as fingers on the cap or the held funnel in the port); returns how many pairs it covers.
    pub fn allow_contact(&mut self, body_prefix: &str, obstacle: &str) -> usize {
        let mut count = 0;
        if let Some(o) = self.obstacle_index(obstacle) {
            for (i, b) in self.robot.bodies.iter().enumerate() {
                if b.name.starts_with(body_prefix) {
                    self.allowed.insert((i, o));
                    count += 1;
                }
            }
        }
        count
    }

    /// Attaches a held object to the chain's tip: `t_tip_object` is its pose in the tip frame (the tip of
    /// `chain`, e.g. the TCP). Self pairs are re-selected; returns the new body's index.
    pub fn attach_to_tip(
        &mut self,
        chain: &SerialChain,
        name: &str,
        t_tip_object: &Isometry3<f64>,
        shape: SharedShape,
    ) -> usize {
        let k = chain.dof() - 1;
        let body =
            super::robot::RobotBody::new(name, BodyFrame::Chain(k), chain.t_last_tip * t_tip_object, shape);
        self.robot.add_body(chain, body);
        self.robot.bodies.len() - 1
    }

    /// Forgets all allowed contacts.
    pub fn clear_allowed_contacts(&mut self) {
        self.allowed.clear();
    }

    /// Name of a pair's first element and second element, for reports.
    pub fn pair_names(&self, kind: &PairKind) -> (String, String) {
        match *kind {
            PairKind::Environment { body, obstacle } => {
                (self.robot.bodies[body].name.clone(), self.obstacles[obstacle].name.clone())
            }
            PairKind::SelfCollision { a, b } => {
                (self.robot.bodies[a].name.clone(), self.robot.bodies[b].name.clone())
            }
        }
    }

    fn update_poses(&mut self, frames: &[Isometry3<f64>]) {
        self.poses.clear();
        self.centres.clear();
        for i in 0..self.robot.bodies.len() {
            let p = self.robot.body_pose(i, frames);
            self.centres.push(p * self.robot.bodies[i].bounding_centre);
            self.poses.push(p);
        }
    }

    /// Every non-allowed pair (environment and self) closer than `max_distance` (m), given the chain frames
    /// (base frame, from [`SerialChain::frames_into`]). Returns the pairs (valid until the next call).
    pub fn pairs_within(&mut self, frames: &[Isometry3<f64>], max_distance: f64) -> &[PairDistance] {
        self.update_poses(frames);
        self.pairs.clear();
        for (bi, body) in self.robot.bodies.iter().enumerate() {
            let c = self.centres[bi];
            for (oi, ob) in self.obstacles.iter().enumerate() {
                if self.allowed.contains(&(bi, oi)) {
                    continue;
                }
                // Sphere–AABB culling.
                let dx = (ob.aabb_min.x - c.x).max(0.0).max(c.x - ob.aabb_max.x);
                let dy = (ob.aabb_min.y - c.y).max(0.0).max(c.y - ob.aabb_max.y);
                let dz = (ob.aabb_min.z - c.z).max(0.0).max(c.z - ob.aabb_max.z);
                if (dx * dx + dy * dy + dz * dz).sqrt() - body.bounding_radius > max_distance {
                    continue;
                }
                if let Some((d, pa, pb, n)) =
                    signed_distance(&self.poses[bi], &*body.shape, &ob.t_base_shape, &*ob.shape, max_distance)
                {
                    self.pairs.push(PairDistance {
                        kind: PairKind::Environment { body: bi, obstacle: oi },
                        distance: d,
                        point_a: pa,
                        point_b: pb,
                        normal: n,
                    });
                }
            }
        }
        for &(a, b) in &self.robot.self_pairs {
            let (ba, bb) = (&self.robot.bodies[a], &self.robot.bodies[b]);
            if (self.centres[a] - self.centres[b]).norm() - ba.bounding_radius - bb.bounding_radius
                > max_distance
            {
                continue;
            }
            if let Some((d, pa, pb, n)) =
                signed_distance(&self.poses[a], &*ba.shape, &self.poses[b], &*bb.shape, max_distance)
            {
                self.pairs.push(PairDistance {
                    kind: PairKind::SelfCollision { a, b },
                    distance: d,
                    point_a: pa,
                    point_b: pb,
                    normal: n,
                });
            }
        }
        &self.pairs
    }

    /// Fills `rows` with one distance row per pair closer than `d_influence`: `d` and `g = ∂d/∂q` from the
    /// witness points, `ḋ = nᵀ (J_a(p_a) − J_b(p_b)) v`. Returns the number of rows.
    pub fn distance_rows(
        &mut self,
        chain: &SerialChain,
        frames: &[Isometry3<f64>],
        d_influence: f64,
        rows: &mut DistanceRows,
    ) -> usize {
        let n = chain.dof();
        rows.clear();
        self.pairs_within(frames, d_influence);
        self.jac_a.resize(n, [0.0; 3]);
        self.jac_b.resize(n, [0.0; 3]);
        self.grad.resize(n, 0.0);
        for p in &self.pairs {
            let (fa, fb) = match p.kind {
                PairKind::Environment { body, .. } => (self.robot.bodies[body].frame, None),
                PairKind::SelfCollision { a, b } => {
                    (self.robot.bodies[a].frame, Some(self.robot.bodies[b].frame))
                }
            };
            self.grad.fill(0.0);
            if let BodyFrame::Chain(k) = fa {
                chain.point_linear_jacobian(frames, k, &p.point_a, &mut self.jac_a);
                for j in 0..n {
                    let c = self.jac_a[j];
                    self.grad[j] += p.normal.x * c[0] + p.normal.y * c[1] + p.normal.z * c[2];
                }
            }
            if let Some(BodyFrame::Chain(k)) = fb {
                chain.point_linear_jacobian(frames, k, &p.point_b, &mut self.jac_b);
                for j in 0..n {
                    let c = self.jac_b[j];
                    self.grad[j] -= p.normal.x * c[0] + p.normal.y * c[1] + p.normal.z * c[2];
                }
            }
            rows.push(p.distance, &self.grad);
        }
        rows.len()
    }

    /// The smallest signed distance over all non-allowed pairs within `max_distance` (m), if any.
    pub fn min_distance(&mut self, frames: &[Isometry3<f64>], max_distance: f64) -> Option<PairDistance> {
        self.pairs_within(frames, max_distance)
            .iter()
            .copied()
            .min_by(|a, b| a.distance.total_cmp(&b.distance))
    }
}
