//! Collision model, distance gradients, and diff-IK with dampers on the real iiwa model.

use nalgebra::{Isometry3, Vector3, Vector6};
use parry3d_f64::shape::SharedShape;
use rand::{Rng, SeedableRng};

use super::*;
use crate::arm::{Arm, Q_READY};
use crate::diffik::{DiffIk, DiffIkParams, DistanceRows, TaskMode};
use crate::ik::pose_error;

fn arm() -> Arm {
    Arm::iiwa(Isometry3::identity(), [0.0, -0.6], 0.085).unwrap()
}

#[test]
fn model_has_bodies_and_no_self_collision_at_ready() {
    let a = arm();
    assert!(a.collision.bodies.len() >= 10, "{:?}", a.collision.bodies);
    assert!(!a.collision.self_pairs.is_empty());
    let mut world = CollisionWorld::new(a.collision.clone(), a.t_world_base);
    let mut frames = vec![Isometry3::identity(); 7];
    a.chain_tcp.frames_into(&Q_READY, &mut frames);
    if let Some(p) = world.min_distance(&frames, 0.0) {
        panic!("self collision at the ready pose: {:?} {}", world.pair_names(&p.kind), p.distance);
    }
    // Random postures: the arm can fold onto itself, and every reported self collision is a real overlap of
    // bodies at least MIN_FRAME_GAP frames apart.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut found = 0;
    for _ in 0..300 {
        let q: Vec<f64> = a.chain_tcp.joints.iter().map(|j| rng.random_range(j.lower..=j.upper)).collect();
        a.chain_tcp.frames_into(&q, &mut frames);
        for p in world.pairs_within(&frames, 0.0).to_vec() {
            if let PairKind::SelfCollision { a: i, b: k } = p.kind {
                let (bi, bk) = (&a.collision.bodies[i], &a.collision.bodies[k]);
                assert!((bi.frame.order() - bk.frame.order()).abs() >= MIN_FRAME_GAP);
                let hit = parry3d_f64::query::intersection_test(
                    &to_pose(&a.collision.body_pose(i, &frames)),
                    &*bi.shape,
                    &to_pose(&a.collision.body_pose(k, &frames)),
                    &*bk.shape,
                )
                .unwrap()
                .intersecting;
                assert!(hit && p.distance <= 1e-9, "{:?} at {}", world.pair_names(&p.kind), p.distance);
                found += 1;
            }
        }
    }
    assert!(found > 0, "no self collision in 300 random postures");
}

#[test]
fn distance_rows_match_finite_differences() {
    let a = arm();
    let mut world = CollisionWorld::new(a.collision.clone(), a.t_world_base);
    // A ball in front of the TCP at the ready pose (curved, so every pair's closest points are unique and the
    // distance is differentiable; flat face-to-face contacts have one-sided derivatives).
    let t_world_tcp = a.world_tcp(&Q_READY);
    let centre = t_world_tcp.translation.vector + Vector3::new(0.12, 0.0, -0.05);
    world.add_obstacle("box", &Isometry3::translation(centre.x, centre.y, centre.z), SharedShape::ball(0.05));
    let chain = &a.chain_tcp;
    let mut frames = vec![Isometry3::identity(); 7];
    let mut rows = DistanceRows::new(7);
    chain.frames_into(&Q_READY, &mut frames);
    let n = world.distance_rows(chain, &frames, 0.3, &mut rows);
    assert!(n > 0);
    // Check the closest row against finite differences of its pair's distance.
    let (imin, _) = (0..n).map(|i| (i, rows.distance(i))).min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    let g = rows.gradient(imin).to_vec();
    // Rows follow the order of the pairs; follow that same pair under perturbation (the fingers tie).
    let kind = world.pairs_within(&frames, 0.3)[imin].kind;
    let d0 = rows.distance(imin);
    let h = 1e-6;
    for k in 0..7 {
        let mut q = Q_READY;
        q[k] += h;
        chain.frames_into(&q, &mut frames);
        let d1 = world.pairs_within(&frames, 0.3).iter().find(|p| p.kind == kind).unwrap().distance;
        let fd = (d1 - d0) / h;
        assert!((fd - g[k]).abs() < 1e-3, "joint {k}: fd {fd} vs {}", g[k]);
    }
}

/// Runs diff-IK towards `target` (T_base_tcp) for `steps`, returns (closest approach to any obstacle over
/// the run, final pose error norm).
fn drive(
    a: &Arm,
    world: &mut CollisionWorld,
    target: &Isometry3<f64>,
    mode: TaskMode,
    steps: usize,
) -> (f64, f64) {
    let chain = &a.chain_tcp;
    let mut params = DiffIkParams::for_chain(chain, 0.01);
    params.task = mode;
    params.q_nominal = Q_READY.to_vec();
    params.damper.d_safe = 0.01;
    params.damper.d_influence = 0.08;
    let mut ik = DiffIk::new(params).unwrap();
    let mut q = Q_READY.to_vec();
    let mut v = vec![0.0; 7];
    let mut v_out = vec![0.0; 7];
    let mut frames = vec![Isometry3::identity(); 7];
    let mut jac = nalgebra::Matrix6xX::zeros(7);
    let mut rows = DistanceRows::new(7);
    let mut closest = f64::INFINITY;
    let mut err = f64::INFINITY;
    for _ in 0..steps {
        let tip = chain.fk_jacobian_into(&q, &mut frames, &mut jac);
        let e = pose_error(target, &tip);
        err = e.norm();
        // Proportional Cartesian command, saturated at 0.2 m/s and 0.5 rad/s.
        let mut vd: Vector6<f64> = 4.0 * e;
        let lin = vd.fixed_rows::<3>(0).norm();
        if lin > 0.2 {
            vd.fixed_rows_mut::<3>(0).scale_mut(0.2 / lin);
        }
        let ang = vd.fixed_rows::<3>(3).norm();
        if ang > 0.5 {
            vd.fixed_rows_mut::<3>(3).scale_mut(0.5 / ang);
        }
        world.distance_rows(chain, &frames, 0.08, &mut rows);
        ik.solve(&q, &v, &jac, &vd, &rows, &mut v_out).unwrap();
        for i in 0..7 {
            q[i] += v_out[i] * 0.01;
        }
        v.copy_from_slice(&v_out);
        assert!(chain.within_limits(&q, 1e-9), "limits: {q:?}");
        chain.frames_into(&q, &mut frames);
        if let Some(p) = world.min_distance(&frames, 0.5) {
            closest = closest.min(p.distance);
        }
    }
    (closest, err)
}

#[test]
fn target_behind_an_obstacle_is_approached_without_collision() {
    let a = arm();
    let chain = &a.chain_tcp;
    let start = chain.fk(&Q_READY);
    // Target 16 cm further out and 16 cm lower; a plate hangs in between, across the straight path.
    let target = Isometry3::from_parts(
        (start.translation.vector + Vector3::new(0.16, 0.0, -0.16)).into(),
        start.rotation,
    );
    let mid_base = start.translation.vector + Vector3::new(0.08, 0.0, -0.08);
    let mid_world = a.t_world_base * nalgebra::Point3::from(mid_base);
    let plate = SharedShape::cuboid(0.01, 0.15, 0.06);
    for mode in [TaskMode::ScaledVelocity, TaskMode::Weighted { weight: 10.0 }] {
        let mut world = CollisionWorld::new(a.collision.clone(), a.t_world_base);
        world.add_obstacle(
            "plate",
            &Isometry3::translation(mid_world.x, mid_world.y, mid_world.z),
            plate.clone(),
        );
        let (closest, err) = drive(&a, &mut world, &target, mode, 600);
        // The damper keeps every pair apart (a little below d_safe is the linearisation of one 10 ms step).
        assert!(closest > 0.005, "{mode:?}: closest approach {closest}");
        // Without the plate the same command reaches the target.
        let mut free = CollisionWorld::new(a.collision.clone(), a.t_world_base);
        let (_, err_free) = drive(&a, &mut free, &target, mode, 600);
        assert!(err_free < 1e-3, "{mode:?}: free-space error {err_free}");
        assert!(err > 0.01, "{mode:?}: went through the plate? error {err}");
    }
}
