//! The arm tracks a joint trajectory: flange within 1 mm of the forward kinematics of the commanded joints.

mod physics_support;

use nalgebra::Vector3;
use physics_support::*;
use robots::models::names;

#[test]
fn flange_tracks_a_trajectory_within_a_millimetre() {
    let system = robots::models::system();
    let mut w = task_world(false, vec![]);
    let start = fk_tcp(&system, &Q_READY);
    let mut plan = CartesianPlan::new(Q_READY);
    plan.move_to(top_down(Vector3::new(0.55, 0.10, 1.05)), 0.2)
        .move_to(top_down(Vector3::new(0.65, -0.10, 0.95)), 0.2)
        .move_to(start, 0.3);
    let plan = plan.build();
    w.set_plan(plan.clone()).unwrap();
    let flange = system.tree.link_id(names::FLANGE).unwrap();
    let (mut q, mut qd) = (Vec::new(), Vec::new());
    let mut worst: f64 = 0.0;
    let mut travelled = 0.0;
    let mut last = w.link_pose(names::FLANGE).unwrap().translation.vector;
    while w.time_s() < plan.end_time() + 0.5 {
        w.step();
        plan.arm.sample(w.time_s(), &mut q, &mut qd);
        let arm: [f64; 7] = q.clone().try_into().unwrap();
        let want = system.tree.link_pose(&robots::SystemModel::compose_q(HEAD, &arm, 0.085), flange);
        let got = w.link_pose(names::FLANGE).unwrap();
        worst = worst.max((want.translation.vector - got.translation.vector).norm());
        travelled += (got.translation.vector - last).norm();
        last = got.translation.vector;
    }
    eprintln!("flange: worst tracking error {:.3} mm over {:.3} m", worst * 1e3, travelled);
    assert!(travelled > 0.4, "the arm barely moved ({travelled} m)");
    assert!(worst < 1e-3, "flange tracking error {:.3} mm", worst * 1e3);
}
