//! The kinematic iiwa14 of the Drake peer benchmark (`../shared/peers/bench_diffik.py`), as a chain.
//!
//! Benchmarks compare against Drake on exactly this model (published joint origins, KUKA's limits), so it
//! lives here beside the chain code; the robot's real model comes from the robots crate's URDF.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::chain::{ChainJoint, ChainJointKind, SerialChain};

/// A kinematic iiwa14 from the published joint origins (0.1575/0.2025/0.2045/0.2155/0.1845/0.2155/0.081 m),
/// KUKA's limits (±170/120/170/120/170/120/175°, 85/85/100/75/130/135/135 °/s). Base `iiwa_link_0`, tip
/// `iiwa_link_ee` (the flange, 0.045 m beyond joint 7's frame). At q = 0 the flange is 1.306 m above the base.
pub fn iiwa14_reference_chain() -> SerialChain {
    let deg = PI / 180.0;
    let lim = [170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0];
    let vel = [85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0];
    let origins: [([f64; 3], [f64; 3]); 7] = [
        ([0.0, 0.0, 0.1575], [0.0, 0.0, 0.0]),
        ([0.0, 0.0, 0.2025], [FRAC_PI_2, 0.0, PI]),
        ([0.0, 0.2045, 0.0], [FRAC_PI_2, 0.0, PI]),
        ([0.0, 0.0, 0.2155], [FRAC_PI_2, 0.0, 0.0]),
        ([0.0, 0.1845, 0.0], [-FRAC_PI_2, PI, 0.0]),
        ([0.0, 0.0, 0.2155], [FRAC_PI_2, 0.0, 0.0]),
        ([0.0, 0.081, 0.0], [-FRAC_PI_2, PI, 0.0]),
    ];
    let joints = (0..7)
        .map(|i| {
            let (xyz, rpy) = origins[i];
            ChainJoint {
                name: format!("iiwa_joint_{}", i + 1),
                kind: ChainJointKind::Revolute,
                t_prev_joint: Isometry3::from_parts(
                    Translation3::new(xyz[0], xyz[1], xyz[2]),
                    UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
                ),
                axis: Vector3::z_axis(),
                lower: -lim[i] * deg,
                upper: lim[i] * deg,
                velocity: vel[i] * deg,
                effort: 300.0,
                tree_q_index: Some(i),
            }
        })
        .collect();
    SerialChain::new("iiwa_link_0", "iiwa_link_ee", joints, Isometry3::translation(0.0, 0.0, 0.045))
}
