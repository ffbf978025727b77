//! Forward kinematics, Jacobians and joint limits of the embedded models.

use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robots::models::{self, names, SystemModel};
use robots::{KinematicTree, LinkId};

fn random_q(tree: &KinematicTree, rng: &mut ChaCha8Rng) -> Vec<f64> {
    tree.joint_limits()
        .iter()
        .map(|l| {
            let (lo, hi) = if l.lower.is_finite() { (l.lower, l.upper) } else { (-3.0, 3.0) };
            rng.random_range(lo..=hi)
        })
        .collect()
}

#[test]
fn iiwa_flange_is_1306_mm_above_the_base_at_zero() {
    let arm = models::iiwa14();
    assert_eq!(arm.num_positions(), 7);
    assert_eq!(arm.link(arm.root_link()).name, names::ARM_BASE);
    let flange = arm.link_id(names::FLANGE).unwrap();
    let t = arm.link_pose(&arm.zero_q(), flange);
    assert!((t.translation.vector - Vector3::new(0.0, 0.0, 1.306)).norm() < 1e-12, "{t}");
    assert!(t.rotation.angle() < 1e-12);
    // Same through link_poses.
    let all = arm.link_poses(&arm.zero_q());
    assert!((all[flange.0].translation.vector.z - 1.306).abs() < 1e-12);
}

#[test]
fn iiwa_joint_axes_alternate_z_y() {
    let arm = models::iiwa14();
    let expected =
        [Vector3::z(), Vector3::y(), Vector3::z(), -Vector3::y(), Vector3::z(), Vector3::y(), Vector3::z()];
    let names = arm.joint_names();
    assert_eq!(names, models::names::JOINTS_ARM.to_vec());
    for (name, axis) in names.iter().zip(expected) {
        let j = &arm.joints()[arm.joint_index(name).unwrap()];
        assert!((j.axis.into_inner() - axis).norm() < 1e-12, "{name}");
    }
    // Bending J2 by +90 degrees about +y swings the flange towards +x.
    let mut q = arm.zero_q();
    q[1] = std::f64::consts::FRAC_PI_2;
    let p = arm.link_pose(&q, arm.link_id(names::FLANGE).unwrap()).translation.vector;
    assert!((p - Vector3::new(0.946, 0.0, 0.36)).norm() < 1e-9, "{p}");
}

#[test]
fn iiwa_limits_and_masses_match_the_data_sheet() {
    let arm = models::iiwa14();
    let lim = [2.967, 2.094, 2.967, 2.094, 2.967, 2.094, 3.054];
    let vel = [1.484, 1.484, 1.745, 1.309, 2.269, 2.356, 2.356];
    let eff = [320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0];
    for (i, l) in arm.joint_limits().iter().enumerate() {
        assert_eq!((l.lower, l.upper, l.velocity, l.effort), (-lim[i], lim[i], vel[i], eff[i]));
    }
    let masses: Vec<f64> = arm.links().iter().filter_map(|l| l.inertial.as_ref().map(|i| i.mass)).collect();
    assert_eq!(masses, vec![5.0, 5.76, 6.35, 3.5, 3.5, 3.5, 1.8, 1.2]);
    for l in arm.links() {
        if let Some(i) = &l.inertial {
            let eig = i.inertia.symmetric_eigenvalues();
            assert!(eig.iter().all(|&e| e > 0.0), "{}", l.name);
            // Triangle inequality of principal moments (physically realisable body).
            assert!(eig[0] + eig[1] >= eig[2] && eig[1] + eig[2] >= eig[0] && eig[0] + eig[2] >= eig[1]);
        }
        if l.name != names::FLANGE {
            assert!(!l.collisions.is_empty() && !l.visuals.is_empty(), "{}", l.name);
            assert!(l.visuals.iter().all(|v| v.rgba.is_some()), "{}", l.name);
        }
    }
}

fn check_jacobian(tree: &KinematicTree, q: &[f64], link: LinkId, p: Point3<f64>) {
    let jac = tree.jacobian(q, link, &p);
    assert_eq!(jac.shape(), (6, tree.num_positions()));
    let h = 1e-6;
    for c in 0..tree.num_positions() {
        let mut qp = q.to_vec();
        let mut qm = q.to_vec();
        qp[c] += h;
        qm[c] -= h;
        let tp = tree.link_pose(&qp, link);
        let tm = tree.link_pose(&qm, link);
        let v = ((tp * p) - (tm * p)) / (2.0 * h);
        // Angular velocity from the rotation difference: R+ R-^T = exp([ω 2h]).
        let w = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
        let jv = jac.fixed_view::<3, 1>(0, c).into_owned();
        let jw = jac.fixed_view::<3, 1>(3, c).into_owned();
        assert!((v - jv).norm() < 1e-6, "linear column {c} of {}: fd {v} vs {jv}", tree.link(link).name);
        assert!((w - jw).norm() < 1e-6, "angular column {c} of {}: fd {w} vs {jw}", tree.link(link).name);
    }
}

#[test]
fn iiwa_jacobian_matches_central_differences() {
    let arm = models::iiwa14();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let flange = arm.link_id(names::FLANGE).unwrap();
    let l4 = arm.link_id("iiwa_link_4").unwrap();
    for _ in 0..20 {
        let q = random_q(&arm, &mut rng);
        check_jacobian(&arm, &q, flange, Point3::new(0.03, -0.02, 0.1));
        check_jacobian(&arm, &q, l4, Point3::new(0.0, 0.05, 0.1));
        // Joints after link 4 do not move it.
        let j = arm.jacobian(&q, l4, &Point3::origin());
        assert!(j.columns(4, 3).iter().all(|&v| v == 0.0));
    }
}

#[test]
fn system_jacobian_matches_central_differences_including_the_mimic_finger() {
    let sys = models::system();
    let tree = &sys.tree;
    assert_eq!(tree.num_positions(), SystemModel::NUM_POSITIONS);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let right_pad = tree.link_id(names::RIGHT_PAD).unwrap();
    let tcp = tree.link_id(names::TCP).unwrap();
    let ir = tree.link_id(names::KINECT_IR).unwrap();
    for _ in 0..10 {
        let q = random_q(tree, &mut rng);
        check_jacobian(tree, &q, right_pad, Point3::new(0.004, 0.002, -0.003));
        check_jacobian(tree, &q, tcp, Point3::origin());
        check_jacobian(tree, &q, ir, Point3::new(0.0, 0.0, 1.0));
        // The finger column of the right pad is nonzero (mimic), of the tcp zero.
        let g = SystemModel::gripper_joint_index();
        assert!(tree.jacobian(&q, right_pad, &Point3::origin()).column(g).norm() > 0.5);
        assert_eq!(tree.jacobian(&q, tcp, &Point3::origin()).column(g).norm(), 0.0);
    }
}

#[test]
fn system_joint_order_and_helpers() {
    let sys = models::system();
    let names_q = sys.tree.joint_names();
    assert_eq!(&names_q[0..2], &[names::JOINT_HEAD_PAN, names::JOINT_HEAD_TILT]);
    assert_eq!(&names_q[SystemModel::arm_joint_range()], &names::JOINTS_ARM);
    assert_eq!(names_q[SystemModel::gripper_joint_index()], names::JOINT_GRIPPER);
    let arm = [0.1, 0.2, 0.3, -0.4, 0.5, 0.6, 0.7];
    let q = SystemModel::compose_q([0.3, -0.6], &arm, 0.05);
    assert_eq!(SystemModel::arm_q(&q), arm);
    assert!((SystemModel::gripper_opening_m(&q) - 0.05).abs() < 1e-15);
    sys.tree.check_limits(&q).unwrap();
}

#[test]
fn system_frames_match_the_layout() {
    let sys = models::system();
    let t = &sys.tree;
    let q = t.zero_q();
    let p = |name: &str| t.link_pose(&q, t.link_id(name).unwrap());
    assert_eq!(t.link(t.root_link()).name, names::TORSO_BASE);
    assert_eq!(sys.links.torso_base, t.root_link());
    assert_eq!(t.link(sys.links.tcp).name, names::TCP);
    assert_eq!(t.link(sys.links.kinect_rgb).name, names::KINECT_RGB);
    assert_eq!(t.link(sys.links.right_pad).name, names::RIGHT_PAD);
    assert!((p(names::ARM_BASE).translation.vector - Vector3::new(0.10, -0.15, 0.78)).norm() < 1e-12);
    assert!((p(names::FLANGE).translation.vector - Vector3::new(0.10, -0.15, 0.78 + 1.306)).norm() < 1e-12);
    let tcp = p(names::TCP);
    let expected_tcp = p(names::FLANGE) * models::t_flange_tcp();
    assert!((tcp.translation.vector - expected_tcp.translation.vector).norm() < 1e-12);
    assert!(tcp.rotation.angle_to(&expected_tcp.rotation) < 1e-12);
    assert!((p(names::HEAD_PAN).translation.vector - Vector3::new(0.0, 0.10, 1.35)).norm() < 1e-12);
    // The IR camera looks along +x of the torso at zero head angles, optical convention.
    let ir = p(names::KINECT_IR);
    assert!((ir.rotation * Vector3::z() - Vector3::x()).norm() < 1e-12);
    assert!((ir.rotation * Vector3::x() + Vector3::y()).norm() < 1e-12);
    assert!((ir.rotation * Vector3::y() + Vector3::z()).norm() < 1e-12);
    // Negative tilt looks down.
    let mut q_down = q.clone();
    q_down[1] = -0.6;
    let view = t.link_pose(&q_down, t.link_id(names::KINECT_IR).unwrap()).rotation * Vector3::z();
    assert!(view.z < -0.5 && view.x > 0.8, "{view}");
    // Pads touch when closed and are 85 mm apart fully open.
    for (opening, gap) in [(0.0, 0.0), (0.085, 0.085)] {
        let q = SystemModel::compose_q([0.0; 2], &[0.0; 7], opening);
        let l = t.relative_pose(&q, t.link_id(names::TCP).unwrap(), t.link_id(names::LEFT_PAD).unwrap());
        let r = t.relative_pose(&q, t.link_id(names::TCP).unwrap(), t.link_id(names::RIGHT_PAD).unwrap());
        let inner = (l.translation.vector.y - 0.004) - (r.translation.vector.y + 0.004);
        assert!((inner - gap).abs() < 1e-12, "opening {opening}: gap {inner}");
        assert!(l.translation.vector.z.abs() < 1e-12 && l.translation.vector.x.abs() < 1e-12);
    }
}

#[test]
fn check_limits_rejects_every_joint_just_outside_and_accepts_inside() {
    for tree in [models::iiwa14(), models::gripper_2f85(), models::torso_head(), models::system().tree] {
        let mid = tree.mid_q();
        tree.check_limits(&mid).unwrap();
        let limits = tree.joint_limits();
        let names = tree.joint_names();
        for (i, l) in limits.iter().enumerate() {
            for (value, ok) in [
                (l.lower, true),
                (l.upper, true),
                (l.lower + 1e-6, true),
                (l.upper - 1e-6, true),
                (l.lower - 1e-6, false),
                (l.upper + 1e-6, false),
                (f64::NAN, false),
            ] {
                let mut q = mid.clone();
                q[i] = value;
                match tree.check_limits(&q) {
                    Ok(()) => assert!(ok, "{} accepted {value}", names[i]),
                    Err(e) => {
                        assert!(!ok, "{} rejected {value}: {e}", names[i]);
                        let msg = e.to_string();
                        assert!(msg.contains(names[i]), "{msg}");
                    }
                }
                let mut c = q.clone();
                if !value.is_nan() {
                    tree.clamp_to_limits(&mut c);
                    tree.check_limits(&c).unwrap();
                    assert!((c[i] - value).abs() <= 1e-6 + 1e-15);
                }
            }
        }
    }
}

#[test]
#[should_panic(expected = "actuated joints")]
fn wrong_q_length_panics_with_a_clear_message() {
    let arm = models::iiwa14();
    let _ = arm.link_poses(&[0.0; 6]);
}

#[test]
fn attach_rejects_name_clashes_and_unknown_parents() {
    let mut arm = models::iiwa14();
    let err = arm.attach(names::FLANGE, models::iiwa14(), Isometry3::identity()).unwrap_err();
    assert!(err.to_string().contains("iiwa_link_0"), "{err}");
    let err = arm.attach("nope", models::gripper_2f85(), Isometry3::identity()).unwrap_err();
    assert!(err.to_string().contains("nope"), "{err}");
    arm.attach(names::FLANGE, models::gripper_2f85(), Isometry3::identity()).unwrap();
    assert_eq!(arm.num_positions(), 8);
    assert_eq!(arm.joint_names().last(), Some(&"finger_joint"));
}
