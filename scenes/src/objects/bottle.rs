//! A 1-litre motor-oil bottle: a rounded-rectangle body, a shoulder that blends into a round neck, and a
//! screw cap.
//!
//! Bottle frame: origin at the bottom centre, resting on z = 0; z up; the body's long side along x.

use crate::primitives::lathe_shaped;
use crate::TriMesh;
use nalgebra::Isometry3;

/// Half length of the body along x, metres.
pub const BOTTLE_HALF_LENGTH_M: f64 = 0.050;
/// Ratio of the body's half width (y) to its half length (x).
pub const BOTTLE_ASPECT: f64 = 0.65;
/// Height of the straight body, metres.
pub const BOTTLE_BODY_HEIGHT_M: f64 = 0.165;
/// Total height including the cap, metres.
pub const BOTTLE_HEIGHT_M: f64 = 0.240;

/// The bottle mesh in the bottle frame: one closed lathe solid whose cross-section goes from a superellipse
/// (|x/a|⁴ + |y/b|⁴ = 1, a rounded rectangle) in the body to a circle at the neck; about 1.0 L inside the
/// outer surface.
pub fn bottle_mesh() -> TriMesh {
    let a = BOTTLE_HALF_LENGTH_M;
    let profile = vec![
        (0.0, 0.0),
        (a - 0.003, 0.0),
        (a, 0.004),
        (a, BOTTLE_BODY_HEIGHT_M),
        (0.046, 0.180),
        (0.030, 0.195),
        (0.016, 0.205),
        (0.016, 0.215),
        (0.0195, 0.215),
        (0.0195, 0.236),
        (0.0175, BOTTLE_HEIGHT_M),
        (0.0, BOTTLE_HEIGHT_M),
    ];
    let rings = profile.clone();
    let shape = move |i: usize, t: f64| {
        let (r, z) = rings[i];
        // 0 in the body, 1 from the neck up: the section morphs from rounded rectangle to circle, never
        // wider across y than the body.
        let blend = ((z - BOTTLE_BODY_HEIGHT_M) / (0.205 - BOTTLE_BODY_HEIGHT_M)).clamp(0.0, 1.0);
        let aspect = (a * BOTTLE_ASPECT / r.max(1e-9)).min(1.0);
        let p = 4.0 - 2.0 * blend;
        let (c, s) = (t.cos(), t.sin());
        // Point on |x|^p + |(y/aspect)|^p = 1 along the ray of angle t, as a multiple of the profile radius.
        let k = (c.abs().powf(p) + (s / aspect).abs().powf(p)).powf(-1.0 / p);
        [c * k, s * k]
    };
    lathe_shaped(&profile, 96, shape)
}

/// `T_bottle_spout`: the top centre of the cap, z up.
pub fn t_bottle_spout() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, BOTTLE_HEIGHT_M)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bottle_is_watertight_and_holds_about_a_litre() {
        let mesh = bottle_mesh();
        assert!(mesh.is_watertight());
        let v = mesh.signed_volume();
        assert!((0.00095..0.00125).contains(&v), "volume {v} m³");
        let (lo, hi) = mesh.aabb().unwrap();
        assert!((hi.x - BOTTLE_HALF_LENGTH_M).abs() < 1e-9);
        assert!((hi.y - BOTTLE_HALF_LENGTH_M * BOTTLE_ASPECT).abs() < 1e-9);
        assert!(lo.z.abs() < 1e-12 && (hi.z - BOTTLE_HEIGHT_M).abs() < 1e-12);
    }
}
