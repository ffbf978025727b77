//! The removable oil-filler cap: a knurled grip on top of a plug that sits in the engine's fill port.
//!
//! Cap frame: origin at the centre of the grip's underside (the seating face that rests on the port rim),
//! z up along the cap axis. The grip spans z ∈ [0, CAP_GRIP_HEIGHT_M]; the plug hangs below, down to
//! z = −CAP_PLUG_LENGTH_M. (Unlike the other objects, the origin is not the lowest point: it is the seat,
//! so that `T_engine_cap_seated = T_engine_port`.)

use super::engine::{t_engine_port, PORT_DEPTH_M};
use crate::primitives::{lathe, lathe_shaped};
use crate::TriMesh;
use nalgebra::Isometry3;

/// Outer radius of the grip at the knurl ridges, metres (the paper's 17 mm cap).
pub const CAP_GRIP_RADIUS_M: f64 = 0.017;
/// Radial depth of the knurl grooves, metres.
pub const CAP_KNURL_DEPTH_M: f64 = 0.0008;
/// Number of knurl ridges around the grip.
pub const CAP_KNURLS: usize = 30;
/// Height of the grip, metres.
pub const CAP_GRIP_HEIGHT_M: f64 = 0.020;
/// Radius of the plug, metres (0.5 mm radial clearance in the 11.5 mm port).
pub const CAP_PLUG_RADIUS_M: f64 = 0.0110;
/// Length of the plug below the seating face, metres (shorter than the port depth, so the plug never
/// bottoms out).
pub const CAP_PLUG_LENGTH_M: f64 = 0.018;

const _: () = assert!(CAP_PLUG_LENGTH_M < PORT_DEPTH_M);

/// The cap mesh in the cap frame: one closed lathe solid (about 7k triangles) with the knurls as ridges.
pub fn cap_mesh() -> TriMesh {
    let r = CAP_GRIP_RADIUS_M;
    let h = CAP_GRIP_HEIGHT_M;
    let valley = r - CAP_KNURL_DEPTH_M;
    let profile = [
        (0.0, -CAP_PLUG_LENGTH_M),
        (CAP_PLUG_RADIUS_M - 0.0006, -CAP_PLUG_LENGTH_M),
        (CAP_PLUG_RADIUS_M, -CAP_PLUG_LENGTH_M + 0.0006),
        (CAP_PLUG_RADIUS_M, 0.0),
        (valley - 0.0006, 0.0),
        (r, 0.0012),     // first knurled ring
        (r, h - 0.0012), // last knurled ring
        (valley - 0.0008, h),
        (0.0, h),
    ];
    let knurled = 5..=6;
    let n = CAP_KNURLS as f64;
    // Ridges are peaks of a raised cosine: the radius is r at a ridge, r − depth midway between ridges.
    let shape = move |i: usize, t: f64| {
        let scale = if knurled.contains(&i) {
            1.0 - (CAP_KNURL_DEPTH_M / r) * 0.5 * (1.0 - (n * t).cos())
        } else {
            1.0
        };
        [scale * t.cos(), scale * t.sin()]
    };
    lathe_shaped(&profile, CAP_KNURLS * 8, shape)
}

/// Pieces for physics, cap frame, each convex: the plug and the grip as plain cylinders (the whole cap's
/// hull would be a cone too wide for the port).
pub fn cap_collision_parts() -> Vec<TriMesh> {
    let plug = [
        (0.0, -CAP_PLUG_LENGTH_M),
        (CAP_PLUG_RADIUS_M, -CAP_PLUG_LENGTH_M),
        (CAP_PLUG_RADIUS_M, 0.0),
        (0.0, 0.0),
    ];
    let grip = [
        (0.0, 0.0),
        (CAP_GRIP_RADIUS_M, 0.0),
        (CAP_GRIP_RADIUS_M, CAP_GRIP_HEIGHT_M),
        (0.0, CAP_GRIP_HEIGHT_M),
    ];
    vec![lathe(&plug, 48), lathe(&grip, 48)]
}

/// `T_engine_cap_seated`: the cap's pose in the engine frame when it sits in the fill port (its seating face
/// on the port rim, axes aligned with the port frame).
pub fn t_engine_cap_seated() -> Isometry3<f64> {
    t_engine_port()
}

/// `T_cap_grasp`: the grasp frame at the middle of the grip (z along the cap axis, up).
pub fn t_cap_grasp() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, CAP_GRIP_HEIGHT_M / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::engine::{engine_mesh, PORT_RADIUS_M, PORT_SEGMENTS};
    use nalgebra::Point3;
    use std::f64::consts::PI;

    fn radius(p: &Point3<f64>) -> f64 {
        (p.x * p.x + p.y * p.y).sqrt()
    }

    #[test]
    fn cap_is_watertight_with_a_17_mm_knurled_grip() {
        let mesh = cap_mesh();
        assert!(mesh.is_watertight());
        assert!(mesh.signed_volume() > 0.0);
        let grip: Vec<f64> = mesh.vertices.iter().filter(|p| p.z > 0.001).map(radius).collect();
        let max = grip.iter().cloned().fold(0.0, f64::max);
        assert!((max - CAP_GRIP_RADIUS_M).abs() < 1e-12, "grip radius {max}");
        // Ridges and grooves: the knurled rings reach both the ridge and the groove radius.
        let min_knurl =
            mesh.vertices.iter().filter(|p| p.z > 0.001 && p.z < 0.019).map(radius).fold(1.0, f64::min);
        assert!((min_knurl - (CAP_GRIP_RADIUS_M - CAP_KNURL_DEPTH_M)).abs() < 1e-6, "groove {min_knurl}");
    }

    #[test]
    fn plug_fits_the_port_with_clearance() {
        let mesh = cap_mesh();
        let plug_max = mesh.vertices.iter().filter(|p| p.z < -1e-9).map(radius).fold(0.0, f64::max);
        let port_min = PORT_RADIUS_M * (PI / PORT_SEGMENTS as f64).cos();
        let clearance = port_min - plug_max;
        assert!(clearance > 0.0004, "radial clearance {clearance}");
        // Seated, no cap vertex below the rim lies outside the plug, and the plug stays above the bore bottom.
        let t_engine_cap = t_engine_cap_seated();
        let t_port = t_engine_port();
        for p in &mesh.vertices {
            let q = t_port.inverse() * (t_engine_cap * p);
            if q.z < 0.0 {
                assert!(radius(&q) <= plug_max + 1e-12);
                assert!(q.z > -PORT_DEPTH_M);
            }
        }
        // The plug's wall never touches the engine: rays from the plug surface outwards hit the bore wall
        // at ≥ the clearance.
        let engine = engine_mesh();
        for k in 0..8 {
            let a = 2.0 * PI * k as f64 / 8.0 + 0.1;
            let d = nalgebra::Vector3::new(a.cos(), a.sin(), 0.0);
            let origin = t_port * Point3::new(0.0, 0.0, -0.01);
            let wall = engine.ray_cast(&origin, &(t_port.rotation * d)).unwrap().t;
            assert!(wall - CAP_PLUG_RADIUS_M > 0.0004);
        }
    }
}
