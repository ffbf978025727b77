//! Tests of the QP layer on hand-made Jacobians (no robot model involved).

use nalgebra::{DVector, Matrix6xX, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;

fn params(n: usize) -> DiffIkParams {
    DiffIkParams {
        dt: 0.01,
        q_lower: vec![-2.0; n],
        q_upper: vec![2.0; n],
        v_lower: vec![-1.0; n],
        v_upper: vec![1.0; n],
        a_max: None,
        q_nominal: vec![0.0; n],
        posture_gain: 1.0,
        alpha_weight: 100.0,
        singular_damping: 1e-3,
        task: TaskMode::ScaledVelocity,
        damper: DamperParams::default(),
        max_collision_rows: 4,
        stuck_alpha: 1e-3,
    }
}

fn random_jacobian(rng: &mut ChaCha8Rng, n: usize) -> Matrix6xX<f64> {
    Matrix6xX::from_fn(n, |_, _| rng.random_range(-1.0..1.0))
}

fn jv(j: &Matrix6xX<f64>, v: &[f64]) -> Vector6<f64> {
    let r = j * DVector::from_column_slice(v);
    Vector6::from_column_slice(r.as_slice())
}

#[test]
fn small_command_is_followed_exactly() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut ik = DiffIk::new(params(7)).unwrap();
    let rows = DistanceRows::new(7);
    let mut v = vec![0.0; 7];
    for _ in 0..50 {
        let j = random_jacobian(&mut rng, 7);
        let vd = Vector6::from_fn(|_, _| rng.random_range(-0.05..0.05));
        let out = ik.solve(&[0.0; 7], &[0.0; 7], &j, &vd, &rows, &mut v).unwrap();
        if out.status != DiffIkStatus::Solved {
            continue; // a random J may need joint speeds above 1 rad/s; checked below
        }
        if out.alpha > 0.999 {
            assert!((jv(&j, &v) - vd).norm() < 1e-5, "J v = {} vs {}", jv(&j, &v), vd);
        }
        assert!(v.iter().all(|x| x.abs() <= 1.0 + 1e-12));
    }
}

#[test]
fn large_command_is_scaled_not_bent() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut ik = DiffIk::new(params(7)).unwrap();
    let rows = DistanceRows::new(7);
    let mut v = vec![0.0; 7];
    let j = random_jacobian(&mut rng, 7);
    let vd = Vector6::new(30.0, -20.0, 10.0, 5.0, 0.0, -8.0);
    let out = ik.solve(&[0.0; 7], &[0.0; 7], &j, &vd, &rows, &mut v).unwrap();
    assert_eq!(out.status, DiffIkStatus::Solved);
    assert!(out.alpha < 0.5 && out.alpha > 0.0, "alpha {}", out.alpha);
    assert!((jv(&j, &v) - vd * out.alpha).norm() < 1e-5 * vd.norm());
    // At least one joint must be on its velocity limit, none beyond.
    let vmax = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!((vmax - 1.0).abs() < 1e-6, "max |v| {vmax}");
}

#[test]
fn position_limits_hold_over_the_step() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut ik = DiffIk::new(params(7)).unwrap();
    let rows = DistanceRows::new(7);
    let mut v = vec![0.0; 7];
    for _ in 0..30 {
        let j = random_jacobian(&mut rng, 7);
        let q: Vec<f64> = (0..7).map(|_| 2.0 - rng.random_range(0.0..0.004)).collect();
        let vd = Vector6::from_fn(|_, _| rng.random_range(-0.5..0.5));
        ik.solve(&q, &[0.0; 7], &j, &vd, &rows, &mut v).unwrap();
        for i in 0..7 {
            let next = q[i] + v[i] * 0.01;
            assert!((-2.0..=2.0 + 1e-12).contains(&next), "joint {i}: {next}");
        }
    }
}

#[test]
fn acceleration_limits_hold() {
    let mut p = params(7);
    p.a_max = Some(vec![5.0; 7]);
    let mut ik = DiffIk::new(p).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let rows = DistanceRows::new(7);
    let mut v = vec![0.0; 7];
    let j = random_jacobian(&mut rng, 7);
    let vd = Vector6::new(0.5, 0.2, -0.3, 0.0, 0.1, 0.0);
    let out = ik.solve(&[0.0; 7], &[0.0; 7], &j, &vd, &rows, &mut v).unwrap();
    assert!(!out.dropped_acceleration_limits);
    assert!(v.iter().all(|x| x.abs() <= 0.05 + 1e-9), "{v:?}");
}

#[test]
fn distance_damper_limits_the_approach() {
    let mut ik = DiffIk::new(params(7)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let j = random_jacobian(&mut rng, 7);
    // The tool moving along +x shrinks the distance at 1 m per metre of motion: g = -(row 0 of J).
    let g: Vec<f64> = (0..7).map(|c| -j[(0, c)]).collect();
    let mut rows = DistanceRows::new(7);
    let d = 0.02;
    rows.push(d, &g);
    let vd = Vector6::new(0.3, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut v = vec![0.0; 7];
    let out = ik.solve(&[0.0; 7], &[0.0; 7], &j, &vd, &rows, &mut v).unwrap();
    assert_eq!(out.collision_rows_used, 1);
    let dd: f64 = g.iter().zip(&v).map(|(a, b)| a * b).sum();
    let bound = -0.5 * (d - 0.01) / (0.10 - 0.01);
    assert!(dd >= bound - 1e-7, "d_dot {dd} < {bound}");
    assert!((dd - bound).abs() < 1e-4, "the damper should bind: {dd} vs {bound}");
    // Below d_safe the arm must not get closer at all.
    rows.clear();
    rows.push(0.005, &g);
    let out = ik.solve(&[0.0; 7], &[0.0; 7], &j, &vd, &rows, &mut v).unwrap();
    let dd: f64 = g.iter().zip(&v).map(|(a, b)| a * b).sum();
    assert!(dd >= -1e-7, "{dd}");
    assert_eq!(out.status, DiffIkStatus::Stuck);
}

#[test]
fn more_rows_than_slots_keeps_the_closest() {
    let mut ik = DiffIk::new(params(7)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let j = random_jacobian(&mut rng, 7);
    let g: Vec<f64> = (0..7).map(|c| -j[(0, c)]).collect();
    let far: Vec<f64> = (0..7).map(|c| -j[(1, c)]).collect();
    let mut rows = DistanceRows::new(7);
    for _ in 0..6 {
        rows.push(0.09, &far);
    }
    rows.push(0.012, &g);
    let vd = Vector6::new(0.3, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut v = vec![0.0; 7];
    let out = ik.solve(&[0.0; 7], &[0.0; 7], &j, &vd, &rows, &mut v).unwrap();
    assert_eq!(out.collision_rows_used, 4);
    let dd: f64 = g.iter().zip(&v).map(|(a, b)| a * b).sum();
    assert!(dd >= -0.5 * 0.002 / 0.09 - 1e-7);
}

#[test]
fn singular_jacobian_does_not_blow_up() {
    let mut ik = DiffIk::new(params(7)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let rows = DistanceRows::new(7);
    let mut v = vec![0.0; 7];
    // Rank 3: two identical columns blocks and zero rows.
    let mut j = random_jacobian(&mut rng, 7);
    for c in 0..7 {
        j[(3, c)] = 0.0;
        j[(4, c)] = 0.0;
        j[(5, c)] = j[(0, c)];
    }
    let vd = Vector6::new(0.1, 0.1, 0.1, 0.1, 0.0, 0.0);
    let out = ik.solve(&[0.0; 7], &[0.0; 7], &j, &vd, &rows, &mut v).unwrap();
    assert!(v.iter().all(|x| x.is_finite() && x.abs() <= 1.0 + 1e-9));
    assert!(out.status != DiffIkStatus::Solved || out.alpha < 1e-3, "{out:?}");
    // A command inside the range of J is still followed.
    let vd = Vector6::new(0.1, 0.05, 0.0, 0.0, 0.0, 0.1);
    let out = ik.solve(&[0.0; 7], &[0.0; 7], &j, &vd, &rows, &mut v).unwrap();
    assert_eq!(out.status, DiffIkStatus::Solved);
    assert!((jv(&j, &v) - vd * out.alpha).norm() < 1e-5);
    // All-zero Jacobian.
    let out = ik.solve(&[0.0; 7], &[0.0; 7], &Matrix6xX::zeros(7), &vd, &rows, &mut v).unwrap();
    assert!(v.iter().all(|x| x.is_finite()));
    assert!(out.alpha < 1e-3);
}

#[test]
fn weighted_mode_matches_least_squares_when_unconstrained() {
    let mut p = params(7);
    p.task = TaskMode::Weighted { weight: 1e3 };
    let mut ik = DiffIk::new(p).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let j = random_jacobian(&mut rng, 7);
    let vd = Vector6::new(0.02, -0.01, 0.03, 0.0, 0.01, -0.02);
    let rows = DistanceRows::new(7);
    let mut v = vec![0.0; 7];
    let out = ik.solve(&[0.0; 7], &[0.0; 7], &j, &vd, &rows, &mut v).unwrap();
    assert_eq!(out.status, DiffIkStatus::Solved);
    assert!((jv(&j, &v) - vd).norm() < 1e-4 * vd.norm().max(1.0), "{}", (jv(&j, &v) - vd).norm());
}

#[test]
fn wrong_lengths_are_errors() {
    let mut ik = DiffIk::new(params(7)).unwrap();
    let rows = DistanceRows::new(7);
    let mut v = vec![0.0; 7];
    let j = Matrix6xX::zeros(6);
    assert!(ik.solve(&[0.0; 7], &[0.0; 7], &j, &Vector6::zeros(), &rows, &mut v).is_err());
    assert!(ik.solve(&[0.0; 6], &[0.0; 7], &Matrix6xX::zeros(7), &Vector6::zeros(), &rows, &mut v).is_err());
    let mut p = params(7);
    p.v_upper.pop();
    assert!(DiffIk::new(p).is_err());
}
