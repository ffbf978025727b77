//! Surfaces of revolution about the z axis.

use crate::TriMesh;
use nalgebra::Point3;
use std::f64::consts::PI;

/// Revolves a closed profile of `(r, z)` points (r ≥ 0, metres) about the z axis with `segments` steps.
///
/// The profile is a closed loop (the last point connects back to the first). Points with r = 0 become
/// single pole vertices and edges running along the axis are skipped, so a profile that goes "from the axis
/// back to the axis" (e.g. `[(0,0), (r,0), (r,h), (0,h)]`) gives a solid, and a loop that never touches the
/// axis gives a ring (torus-like) solid such as a thin-walled funnel. Either orientation of the profile is
/// accepted; the result is wound outward. The profile must not cross itself.
pub fn lathe(profile: &[(f64, f64)], segments: usize) -> TriMesh {
    lathe_shaped(profile, segments, |_, theta| [theta.cos(), theta.sin()])
}

/// [`lathe`] with a non-circular cross-section: profile point `i` at angle θ becomes
/// `(r·s[0], r·s[1], z)` with `s = shape(i, θ)` (a circle is `[cos θ, sin θ]`). Use it for knurls, flutes
/// and rounded-rectangle bodies. `shape` must keep each ring star-shaped about the axis and must not make
/// neighbouring rings cross.
pub fn lathe_shaped(
    profile: &[(f64, f64)],
    segments: usize,
    shape: impl Fn(usize, f64) -> [f64; 2],
) -> TriMesh {
    let segments = segments.max(3);
    let n = profile.len();
    let mut vertices = Vec::new();
    // Per profile point: the first vertex index and whether it is a pole.
    let mut rings: Vec<(u32, bool)> = Vec::with_capacity(n);
    for (i, &(r, z)) in profile.iter().enumerate() {
        if r <= 0.0 {
            rings.push((vertices.len() as u32, true));
            vertices.push(Point3::new(0.0, 0.0, z));
        } else {
            rings.push((vertices.len() as u32, false));
            for j in 0..segments {
                let s = shape(i, 2.0 * PI * j as f64 / segments as f64);
                vertices.push(Point3::new(r * s[0], r * s[1], z));
            }
        }
    }
    let seg = segments as u32;
    let mut triangles = Vec::new();
    for i in 0..n {
        let (a0, a_pole) = rings[i];
        let (b0, b_pole) = rings[(i + 1) % n];
        if n < 2 || (a_pole && b_pole) {
            continue;
        }
        for j in 0..seg {
            let k = (j + 1) % seg;
            let (a, b) = if a_pole { (a0, a0) } else { (a0 + j, a0 + k) };
            let (d, c) = if b_pole { (b0, b0) } else { (b0 + j, b0 + k) };
            // Quad a-b-c-d; a pole collapses one of its two triangles.
            if !a_pole {
                triangles.push([a, b, c]);
            }
            if !b_pole {
                triangles.push([a, c, d]);
            }
        }
    }
    let mesh = TriMesh::new(vertices, triangles);
    if mesh.signed_volume() < 0.0 {
        mesh.flipped()
    } else {
        mesh
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tube_profile_gives_a_watertight_ring_with_the_annulus_volume() {
        // Square profile away from the axis: a tube of inner radius 1, outer 2, height 1.
        let tube = lathe(&[(1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0)], 256);
        assert!(tube.is_watertight());
        let exact = PI * (4.0 - 1.0);
        assert!((tube.signed_volume() - exact).abs() / exact < 1e-3);
        // Reversed profile: same solid, still outward.
        let rev = lathe(&[(1.0, 1.0), (2.0, 1.0), (2.0, 0.0), (1.0, 0.0)], 256);
        assert!((rev.signed_volume() - tube.signed_volume()).abs() < 1e-12);
    }

    #[test]
    fn shaped_lathe_makes_square_sections() {
        // A shape that maps the circle onto the unit square's boundary.
        let square = |_: usize, t: f64| {
            let (c, s) = (t.cos(), t.sin());
            let m = c.abs().max(s.abs());
            [c / m, s / m]
        };
        let mesh = lathe_shaped(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)], 4 * 32, square);
        assert!(mesh.is_watertight());
        assert!((mesh.signed_volume() - 4.0).abs() < 1e-9);
    }
}
