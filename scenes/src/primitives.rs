//! Watertight primitive solids, outward (CCW) winding, metres.
//!
//! Boxes, cylinders and frusta are centred on the origin with their axis along z; `lathe` and `extrude`
//! place geometry where their profile says. Every function here returns a closed, consistently oriented
//! mesh (`is_watertight()` and positive `signed_volume()`) for valid inputs (positive sizes, a simple
//! profile or polygon); callers validate user input before calling.

mod extrude;
mod lathe;

pub use extrude::{extrude, triangulate_polygon};
pub use lathe::{lathe, lathe_shaped};

use crate::TriMesh;
use nalgebra::{Point3, Vector3};
use std::f64::consts::PI;

/// An axis-aligned box with edge lengths `size` (x, y, z), centred on the origin: 8 shared vertices,
/// 12 triangles.
pub fn cuboid(size: Vector3<f64>) -> TriMesh {
    let h = size / 2.0;
    let vertices = (0..8)
        .map(|i| {
            let s = |bit: usize| if i & bit != 0 { 1.0 } else { -1.0 };
            Point3::new(s(1) * h.x, s(2) * h.y, s(4) * h.z)
        })
        .collect();
    let triangles = vec![
        [0, 2, 3],
        [0, 3, 1], // -z
        [4, 5, 7],
        [4, 7, 6], // +z
        [0, 1, 5],
        [0, 5, 4], // -y
        [2, 6, 7],
        [2, 7, 3], // +y
        [0, 4, 6],
        [0, 6, 2], // -x
        [1, 3, 7],
        [1, 7, 5], // +x
    ];
    TriMesh::new(vertices, triangles)
}

/// A capped cylinder of `radius` and `height` along z, centred on the origin, with `segments` sides
/// (vertices on the radius).
pub fn cylinder(radius: f64, height: f64, segments: usize) -> TriMesh {
    frustum(radius, radius, height, segments)
}

/// A capped cone frustum along z, centred on the origin: radius `r_bottom` at z = -height/2 and `r_top` at
/// +height/2. A zero radius gives a pointed cone.
pub fn frustum(r_bottom: f64, r_top: f64, height: f64, segments: usize) -> TriMesh {
    let z = height / 2.0;
    let mut profile = vec![(0.0, -z), (r_bottom, -z)];
    if r_top > 0.0 {
        profile.push((r_top, z));
    }
    profile.push((0.0, z));
    lathe(&profile, segments)
}

/// A UV sphere of `radius` centred on the origin: `segments` around z, `rings` from pole to pole.
pub fn sphere(radius: f64, segments: usize, rings: usize) -> TriMesh {
    let rings = rings.max(2);
    let profile: Vec<(f64, f64)> = (0..=rings)
        .map(|i| {
            let a = -PI / 2.0 + PI * i as f64 / rings as f64;
            (radius * a.cos(), radius * a.sin())
        })
        .collect();
    lathe(&snap_poles(profile), segments)
}

/// A capsule along z centred on the origin: a cylinder of `radius` and `length` with hemispherical ends
/// (`rings_per_cap` rings each); total length `length + 2 radius`.
pub fn capsule(radius: f64, length: f64, segments: usize, rings_per_cap: usize) -> TriMesh {
    let n = rings_per_cap.max(1);
    let mut profile = Vec::new();
    for i in 0..=n {
        let a = -PI / 2.0 + (PI / 2.0) * i as f64 / n as f64;
        profile.push((radius * a.cos(), -length / 2.0 + radius * a.sin()));
    }
    for i in 0..=n {
        let a = (PI / 2.0) * i as f64 / n as f64;
        profile.push((radius * a.cos(), length / 2.0 + radius * a.sin()));
    }
    lathe(&snap_poles(profile), segments)
}

/// Sets the first and last profile radii to exactly zero (cos(±π/2) is 6e-17, not 0).
fn snap_poles(mut profile: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    if let Some(first) = profile.first_mut() {
        first.0 = 0.0;
    }
    if let Some(last) = profile.last_mut() {
        last.0 = 0.0;
    }
    profile
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(mesh: &TriMesh, volume: f64, rel: f64) {
        assert!(mesh.is_watertight());
        let v = mesh.signed_volume();
        assert!((v - volume).abs() <= rel * volume, "volume {v} vs {volume}");
    }

    #[test]
    fn primitives_are_watertight_with_the_right_volume() {
        check(&cuboid(Vector3::new(0.1, 0.2, 0.3)), 0.006, 1e-12);
        check(&cylinder(0.05, 0.2, 128), PI * 0.0025 * 0.2, 1e-3);
        check(&frustum(0.05, 0.0, 0.3, 128), PI * 0.0025 * 0.3 / 3.0, 1e-3);
        check(&frustum(0.05, 0.02, 0.3, 128), PI * 0.3 / 3.0 * (0.0025 + 0.001 + 0.0004), 1e-3);
        check(&sphere(0.1, 64, 32), 4.0 / 3.0 * PI * 1e-3, 5e-3);
        check(&capsule(0.1, 0.2, 64, 16), 4.0 / 3.0 * PI * 1e-3 + PI * 0.01 * 0.2, 5e-3);
    }

    #[test]
    fn cylinder_spans_its_height_and_radius() {
        let (lo, hi) = cylinder(0.05, 0.2, 32).aabb().unwrap();
        assert!((lo.z + 0.1).abs() < 1e-12 && (hi.z - 0.1).abs() < 1e-12);
        assert!((hi.x - 0.05).abs() < 1e-12);
    }
}
