//! Sleeping fingers (see [`PhysicsParams::finger_sleep`](super::PhysicsParams::finger_sleep)): while the
//! gripper is commanded open, its fingers rest at the open stop and nothing touches them, the two finger
//! links are welded into the hand (their colliders and masses moved onto the hand body, their multibody
//! joints removed), so each step's joint-space matrix is 7x7 over 8 links instead of 9x9 over 10 and the
//! finger's motor, limit and coupling rows leave the solver. They are rebuilt at their welded travel, at rest
//! relative to the hand, before the first step with a Close command or after a step with a finger contact.

use nalgebra::{Isometry3, Matrix3, Point3};
use rapier3d_f64::dynamics::{GenericJoint, RigidBodyHandle};
use rapier3d_f64::geometry::ColliderHandle;
use rapier3d_f64::parry::mass_properties::MassProperties;
use serde::{Deserialize, Serialize};

use super::{finger_coupling, JointRef, OwnerKind, PhysicsWorld};
use crate::physics::convert::{iso_from_rapier, iso_to_rapier, mat3_to_rapier, vec_to_rapier};
use crate::physics::params::RobotModel;
use crate::physics::plan::GripperAction;
use crate::physics::robot::{combine_mass_parts, MassPart};

/// Steps the fingers must be quiet (open command, at rest, untouched) before they are welded.
const QUIET_STEPS: u32 = 10;
/// Joint speed under which a finger counts as at rest (m/s): 0.1 µm per step.
const REST_SPEED_MPS: f64 = 1.0e-4;

/// One welded finger: what its rebuild needs.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct WeldedFinger {
    /// Robot body of the finger.
    body: usize,
    /// Its joint travel at the weld (m).
    q: f64,
    /// Its pose in the hand body (`T_hand_finger`).
    t_hand_finger: Isometry3<f64>,
    /// Its multibody joint as it was (frames, limits, motor).
    joint: GenericJoint,
    /// Its colliders with their poses in the finger body.
    colliders: Vec<(ColliderHandle, Isometry3<f64>)>,
}

/// Sleep state of the fingers (part of the controller state, so snapshots carry it).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(super) struct FingerSleep {
    /// Consecutive quiet steps.
    quiet_steps: u32,
    /// The welded fingers, leader first; empty while awake.
    welded: Vec<WeldedFinger>,
}

impl FingerSleep {
    /// Travel of a welded finger (m), `None` when the body is not a welded finger.
    pub(super) fn welded_travel(&self, body: usize) -> Option<f64> {
        self.welded.iter().find(|w| w.body == body).map(|w| w.q)
    }

    /// Are the fingers welded into the hand?
    pub(super) fn asleep(&self) -> bool {
        !self.welded.is_empty()
    }
}

impl PhysicsWorld {
    /// The finger bodies that can sleep and their hand body: the gripper's leader and follower, multibody
    /// joints on the same parent with nothing below them. `None` when this world's fingers never sleep.
    /// Decided once, at construction ([`PhysicsWorld::sleepable`]).
    pub(super) fn find_sleepable_fingers(&self) -> Option<(Vec<usize>, usize)> {
        if !self.params.finger_sleep || self.params.robot_model != RobotModel::Multibody {
            return None;
        }
        let g = self.gripper.as_ref()?;
        let fingers: Vec<usize> = std::iter::once(g.leader).chain(g.follower).collect();
        let hand = self.robot.bodies[g.leader].parent?;
        for &f in &fingers {
            let ok = self.robot.bodies[f].parent == Some(hand)
                && self.subtree[f].len() == 1
                && matches!(self.robot_joints[f], Some(JointRef::Multibody(_)));
            if !ok {
                return None;
            }
        }
        Some((fingers, hand))
    }

    /// Is any finger collider (welded or not) in contact after the last step?
    fn finger_touched(&self) -> bool {
        let is_finger_owner = |o: usize| {
            matches!(self.owners.get(o).map(|o| &o.kind),
                Some(OwnerKind::Robot { body, .. }) if self.is_finger_body(*body))
        };
        self.contacts_now.iter().any(|c| is_finger_owner(c.a) || is_finger_owner(c.b))
    }

    /// Before a step: rebuilds welded fingers when the gripper is told to close or a finger was touched.
    pub(super) fn wake_fingers_if_needed(&mut self) {
        if !self.ctrl.finger_sleep.asleep() {
            return;
        }
        if self.gripper_command() == GripperAction::Close || self.finger_touched() {
            self.wake_fingers();
        }
    }

    /// After a step: counts quiet steps and welds the fingers after [`QUIET_STEPS`]; while welded, moves the
    /// (disabled) finger bodies with the hand so link poses and kinematics stay current.
    pub(super) fn update_finger_sleep(&mut self) {
        let Some((fingers, hand)) = self.sleepable.as_ref() else { return };
        let hand = *hand;
        let t_world_hand = iso_from_rapier(self.rapier.bodies[self.robot_bodies[hand]].position());
        if self.ctrl.finger_sleep.asleep() {
            for w in &self.ctrl.finger_sleep.welded {
                let pose = iso_to_rapier(&(t_world_hand * w.t_hand_finger));
                self.rapier.bodies[self.robot_bodies[w.body]].set_position(pose, false);
            }
            return;
        }
        let quiet = self.gripper_command() == GripperAction::Open
            && !self.finger_touched()
            && fingers.iter().all(|&f| self.joint_state(f).is_some_and(|(_, qd)| qd.abs() < REST_SPEED_MPS));
        let s = &mut self.ctrl.finger_sleep;
        s.quiet_steps = if quiet { s.quiet_steps + 1 } else { 0 };
        if s.quiet_steps >= QUIET_STEPS {
            let fingers = fingers.clone();
            self.weld_fingers(&fingers, hand, &t_world_hand);
        }
    }

    /// The hand's mass properties with the given welded fingers on it (body frame); with none, exactly the
    /// ones the hand was built with.
    fn hand_mass_properties(&self, hand: usize, welded: &[WeldedFinger]) -> MassProperties {
        let body = &self.robot.bodies[hand];
        if welded.is_empty() {
            return MassProperties::with_inertia_matrix(
                vec_to_rapier(&body.com),
                body.mass,
                mat3_to_rapier(&self.body_inertia[hand]),
            );
        }
        let mut parts: Vec<MassPart> = vec![(body.mass, body.com, self.body_inertia[hand])];
        for w in welded {
            let f = &self.robot.bodies[w.body];
            let r = w.t_hand_finger.rotation.to_rotation_matrix();
            let inertia: Matrix3<f64> = r.matrix() * self.body_inertia[w.body] * r.matrix().transpose();
            parts.push((f.mass, (w.t_hand_finger * Point3::from(f.com)).coords, inertia));
        }
        let (mass, com, inertia) = combine_mass_parts(&parts);
        MassProperties::with_inertia_matrix(vec_to_rapier(&com), mass, mat3_to_rapier(&inertia))
    }

    fn weld_fingers(&mut self, fingers: &[usize], hand: usize, t_world_hand: &Isometry3<f64>) {
        let hand_h = self.robot_bodies[hand];
        let mut welded = Vec::with_capacity(fingers.len());
        for &f in fingers {
            let Some(JointRef::Multibody(h)) = self.robot_joints[f] else { return };
            let (Some((q, _)), Some((mb, id))) = (self.joint_state(f), self.rapier.multibody_joints.get(h))
            else {
                return;
            };
            let Some(link) = mb.link(id) else { return };
            let finger_h = self.robot_bodies[f];
            let t_world_finger = iso_from_rapier(self.rapier.bodies[finger_h].position());
            let colliders = self.rapier.bodies[finger_h]
                .colliders()
                .iter()
                .filter_map(|&c| {
                    let p = self.rapier.colliders.get(c)?.position_wrt_parent()?;
                    Some((c, iso_from_rapier(p)))
                })
                .collect();
            welded.push(WeldedFinger {
                body: f,
                q,
                t_hand_finger: t_world_hand.inverse() * t_world_finger,
                joint: link.joint.data,
                colliders,
            });
        }
        let mprops = self.hand_mass_properties(hand, &welded);
        for w in &welded {
            let finger_h = self.robot_bodies[w.body];
            if let Some(JointRef::Multibody(h)) = self.robot_joints[w.body] {
                self.rapier.multibody_joints.remove(h, false);
            }
            for (c, t_finger_collider) in &w.colliders {
                if let Some(col) = self.rapier.colliders.get_mut(*c) {
                    // The pose in the new parent first: re-parenting places the collider with it.
                    col.set_position_wrt_parent(iso_to_rapier(&(w.t_hand_finger * t_finger_collider)));
                }
                self.rapier.colliders.set_parent(*c, Some(hand_h), &mut self.rapier.bodies);
            }
            self.rapier.bodies[finger_h].set_enabled(false);
        }
        self.rapier.bodies[hand_h].set_additional_mass_properties(mprops, false);
        tracing::trace!(t = self.time_s, "fingers welded into the hand");
        self.ctrl.finger_sleep = FingerSleep { quiet_steps: 0, welded };
    }

    fn wake_fingers(&mut self) {
        let Some(hand) = self.sleepable.as_ref().map(|s| s.1) else { return };
        let welded = std::mem::take(&mut self.ctrl.finger_sleep.welded);
        self.ctrl.finger_sleep.quiet_steps = 0;
        let hand_h = self.robot_bodies[hand];
        let own = self.hand_mass_properties(hand, &[]);
        self.rapier.bodies[hand_h].set_additional_mass_properties(own, false);
        let t_world_hand = iso_from_rapier(self.rapier.bodies[hand_h].position());
        let mut inserted: Vec<(RigidBodyHandle, f64)> = Vec::with_capacity(welded.len());
        for w in &welded {
            let finger_h = self.robot_bodies[w.body];
            for (c, t_finger_collider) in &w.colliders {
                if let Some(col) = self.rapier.colliders.get_mut(*c) {
                    col.set_position_wrt_parent(iso_to_rapier(t_finger_collider));
                }
                self.rapier.colliders.set_parent(*c, Some(finger_h), &mut self.rapier.bodies);
            }
            let rb = &mut self.rapier.bodies[finger_h];
            rb.set_enabled(true);
            rb.set_position(iso_to_rapier(&(t_world_hand * w.t_hand_finger)), false);
            match self.rapier.multibody_joints.insert(hand_h, finger_h, w.joint, false) {
                Some(h) => self.robot_joints[w.body] = Some(JointRef::Multibody(h)),
                None => {
                    tracing::error!(body = w.body, "could not rebuild a finger joint");
                    return;
                }
            }
            inserted.push((finger_h, w.q));
        }
        // The rebuilt joints start at zero travel: move them to where they were welded, at rest.
        let Some(&(first, _)) = inserted.first() else { return };
        let Some(first_link) = self.rapier.multibody_joints.rigid_body_link(first).copied() else { return };
        let links: Vec<Option<usize>> = inserted
            .iter()
            .map(|(h, _)| self.rapier.multibody_joints.rigid_body_link(*h).map(|l| l.id))
            .collect();
        let coupling = self.gripper.as_ref().and_then(|g| {
            let m = self.robot.bodies[g.follower?].joint.as_ref()?.mimic.clone()?;
            Some((m.multiplier, m.offset))
        });
        let Some(mb) = self.rapier.multibody_joints.get_multibody_mut(first_link.multibody) else { return };
        let mut disp = vec![0.0; mb.ndofs()];
        for (id, (_, q)) in links.iter().zip(&inserted) {
            if let Some(link) = id.and_then(|id| mb.link(id)) {
                disp[link.assembly_id()] = *q;
            }
        }
        mb.apply_displacements(&disp);
        if let (Some((coeff, offset)), [Some(l1), Some(l2)]) = (coupling, links.as_slice()) {
            mb.add_dof_coupling(finger_coupling(*l1, *l2, coeff, offset));
        }
        mb.forward_kinematics(&self.rapier.bodies, false);
        mb.update_rigid_bodies(&mut self.rapier.bodies, false);
        tracing::trace!(t = self.time_s, "fingers rebuilt");
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

    use crate::physics::convert::iso_from_rapier;
    use crate::physics::robot::combine_mass_parts;
    use crate::physics::setup::system_world;
    use crate::physics::world::MultibodyJointHandle;
    use crate::physics::{PhysicsParams, PhysicsWorld};

    /// Mass, world centre of mass and world inertia about it of robot bodies `bodies`, from the spec and the
    /// bodies' current poses.
    fn parts_in_world(w: &PhysicsWorld, bodies: &[usize]) -> (f64, Vector3<f64>, Matrix3<f64>) {
        let parts: Vec<_> = bodies
            .iter()
            .map(|&b| {
                let t = iso_from_rapier(w.rapier.bodies[w.robot_bodies[b]].position());
                let r = t.rotation.to_rotation_matrix();
                let body = &w.robot.bodies[b];
                let inertia = r.matrix() * w.body_inertia[b] * r.matrix().transpose();
                (body.mass, (t * Point3::from(body.com)).coords, inertia)
            })
            .collect();
        combine_mass_parts(&parts)
    }

    /// Welding moves the fingers' mass onto the hand (mass, centre and inertia of the three bodies) and their
    /// DoFs out of the multibody; waking restores both.
    #[test]
    fn welding_moves_the_finger_mass_onto_the_hand_and_back() {
        let system = robots::models::system();
        let q = [0.0, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0];
        let spec = system_world(&system, Isometry3::identity(), [0.0, -0.6], &q, vec![]).unwrap();
        let mut w = PhysicsWorld::new(&spec, PhysicsParams::default()).unwrap();
        let (fingers, hand) = w.sleepable.clone().expect("the 2F-85's fingers can sleep");
        let hand_h = w.robot_bodies[hand];
        let ndofs = |w: &PhysicsWorld| {
            w.rapier.multibody_joints.get(MultibodyJointHandle(hand_h.0)).map(|(mb, _)| mb.ndofs()).unwrap()
        };
        w.step();
        assert!(!w.fingers_asleep());
        let awake_dofs = ndofs(&w);
        w.run_for(0.05);
        assert!(w.fingers_asleep(), "the idle open fingers did not sleep");
        w.step();
        let mut all = vec![hand];
        all.extend(&fingers);
        let (mass, com, inertia) = parts_in_world(&w, &all);
        let rb = &w.rapier.bodies[hand_h];
        assert!((rb.mass() - mass).abs() < 1e-12, "welded hand {} kg, want {mass}", rb.mass());
        let got_com = crate::physics::convert::vec_from_rapier(rb.center_of_mass());
        assert!((got_com - com).norm() < 1e-9, "welded centre of mass {got_com:?}, want {com:?}");
        let local = rb.mass_properties().local_mprops.reconstruct_inertia_matrix().to_cols_array();
        let r = iso_from_rapier(rb.position()).rotation.to_rotation_matrix();
        let got = r.matrix() * Matrix3::from_column_slice(&local) * r.matrix().transpose();
        assert!((got - inertia).norm() < 1e-9 * inertia.norm(), "welded inertia {got}, want {inertia}");
        assert_eq!(ndofs(&w), awake_dofs - fingers.len());
        w.wake_fingers();
        assert!(!w.fingers_asleep());
        w.step();
        assert!((w.rapier.bodies[hand_h].mass() - w.robot.bodies[hand].mass).abs() < 1e-12);
        assert_eq!(ndofs(&w), awake_dofs);
    }
}
