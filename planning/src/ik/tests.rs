//! IK on the reference iiwa14 chain: random reachable targets, limits, unreachable targets.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::kinematics::iiwa14_reference_chain;

const Q_NOMINAL: [f64; 7] = [0.0, 0.6, 0.0, -1.4, 0.0, 1.0, 0.0];

#[test]
fn thousand_random_reachable_targets() {
    let chain = iiwa14_reference_chain();
    let mut ik = IkSolver::new(chain.clone(), IkParams::default());
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut ok = 0;
    let n = 1000;
    for _ in 0..n {
        let q_true: Vec<f64> = chain.joints.iter().map(|j| rng.random_range(j.lower..=j.upper)).collect();
        let target = chain.fk(&q_true);
        if let Ok(sol) = ik.solve(&target, &Q_NOMINAL) {
            assert!(chain.within_limits(&sol.q, 0.0), "limits violated: {:?}", sol.q);
            let reached = chain.fk(&sol.q);
            let pos = (reached.translation.vector - target.translation.vector).norm();
            let ang = reached.rotation.angle_to(&target.rotation);
            if pos < 1e-4 && ang < 0.01f64.to_radians() {
                ok += 1;
            }
        }
    }
    assert!(ok as f64 >= 0.995 * n as f64, "IK success {ok}/{n}");
}

#[test]
fn unreachable_target_fails_cleanly_with_its_error() {
    let chain = iiwa14_reference_chain();
    let params = IkParams { max_restarts: 3, ..Default::default() };
    let mut ik = IkSolver::new(chain, params);
    // 2 m away: the arm reaches about 1.3 m.
    let target = Isometry3::from_parts(Translation3::new(2.0, 0.0, 0.5), UnitQuaternion::identity());
    match ik.solve(&target, &Q_NOMINAL) {
        Err(crate::PlanningError::IkFailed { pos_err_m, .. }) => assert!(pos_err_m > 0.5, "{pos_err_m}"),
        other => panic!("expected IkFailed, got {other:?}"),
    }
}

#[test]
fn same_seed_same_answer() {
    let chain = iiwa14_reference_chain();
    let target = chain.fk(&[1.0, -1.0, 2.0, -1.5, 2.5, 1.5, -2.0]);
    let a = IkSolver::new(chain.clone(), IkParams::default()).solve(&target, &Q_NOMINAL).unwrap();
    let b = IkSolver::new(chain, IkParams::default()).solve(&target, &Q_NOMINAL).unwrap();
    assert_eq!(a.q, b.q);
}

#[test]
fn singular_targets_do_not_blow_up() {
    // Straight up (q = 0) is a singular configuration (joints 1, 3, 5, 7 aligned).
    let chain = iiwa14_reference_chain();
    let mut ik = IkSolver::new(chain.clone(), IkParams::default());
    let target = chain.fk(&[0.0; 7]);
    let sol = ik.solve(&target, &[0.0; 7]).unwrap();
    assert!(sol.q.iter().all(|x| x.is_finite()));
    let sol = ik.solve(&target, &Q_NOMINAL).unwrap();
    assert!(sol.position_error < 1e-6 && chain.within_limits(&sol.q, 0.0));
}
