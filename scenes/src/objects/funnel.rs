//! A thin-walled funnel, standing on its wide rim with the spout pointing up.
//!
//! Funnel frame: origin at the centre of the rim, resting on z = 0; z up along the axis, towards the tip.
//! From the rim (radius 60 mm) a cone rises to a cylindrical grasp collar (radius 19.5 mm, 30 mm tall), then
//! a short taper and the spout, which ends in a tip of outer radius [`FUNNEL_TIP_OUTER_RADIUS_M`]. The wall
//! is [`FUNNEL_WALL_M`] thick everywhere (measured normal to the wall): the mesh is the lathe of the closed
//! wall cross-section, a watertight ring-shaped solid whose inside is open (concave) from rim to tip.

use crate::primitives::lathe;
use crate::TriMesh;
use nalgebra::{Isometry3, Vector2};

/// Outer radius of the spout tip, metres (the paper's 8 mm).
pub const FUNNEL_TIP_OUTER_RADIUS_M: f64 = 0.008;
/// Wall thickness, metres.
pub const FUNNEL_WALL_M: f64 = 0.0015;
/// Outer radius of the rim, metres.
pub const FUNNEL_RIM_RADIUS_M: f64 = 0.060;
/// Height of the tip above the rim, metres.
pub const FUNNEL_HEIGHT_M: f64 = 0.168;
/// Outer radius of the cylindrical grasp collar, metres.
pub const FUNNEL_COLLAR_RADIUS_M: f64 = 0.0195;
/// Segments around the axis (vertices on the radius, so the tip's outer radius is exact at the vertices).
const SEGMENTS: usize = 96;

/// The outer wall profile (r, z) from the rim up to the tip.
fn outer_profile() -> Vec<(f64, f64)> {
    vec![
        (FUNNEL_RIM_RADIUS_M, 0.0),
        (FUNNEL_RIM_RADIUS_M, 0.008),
        (FUNNEL_COLLAR_RADIUS_M, 0.078),
        (FUNNEL_COLLAR_RADIUS_M, 0.108),
        (0.0105, 0.118),
        (FUNNEL_TIP_OUTER_RADIUS_M, FUNNEL_HEIGHT_M),
    ]
}

/// The inner wall: the outer profile offset by the wall thickness towards the inside (mitred corners), with
/// the two end points slid along their segments to the rim and tip planes so both end faces are flat.
fn inner_profile(outer: &[(f64, f64)], t: f64) -> Vec<(f64, f64)> {
    let p: Vec<Vector2<f64>> = outer.iter().map(|&(r, z)| Vector2::new(r, z)).collect();
    let n = p.len();
    // Inward normal of segment i (p[i] → p[i+1]): the direction rotated by +90° in the (r, z) plane.
    let normal = |i: usize| {
        let d = (p[i + 1] - p[i]).normalize();
        Vector2::new(-d.y, d.x)
    };
    let mut inner = Vec::with_capacity(n);
    for i in 0..n {
        let q = if i == 0 || i == n - 1 {
            let seg = if i == 0 { 0 } else { n - 2 };
            let d = (p[seg + 1] - p[seg]).normalize();
            let o = p[i] + normal(seg) * t;
            // Slide along the segment back to the end point's height.
            o + d * ((p[i].y - o.y) / d.y)
        } else {
            let (a, b) = (normal(i - 1), normal(i));
            p[i] + (a + b) * (t / (1.0 + a.dot(&b)))
        };
        inner.push((q.x, q.y));
    }
    inner
}

/// The funnel mesh in the funnel frame (about 2k triangles).
pub fn funnel_mesh() -> TriMesh {
    let outer = outer_profile();
    let inner = inner_profile(&outer, FUNNEL_WALL_M);
    let mut profile = outer;
    profile.extend(inner.into_iter().rev());
    lathe(&profile, SEGMENTS)
}

/// Pieces for physics, funnel frame: one solid frustum per segment of the outer wall (rim band, cone,
/// collar, taper, spout), each convex. The inside is filled: nothing enters the funnel in the task, and the
/// whole funnel's hull would make the spout far too fat for the port.
pub fn funnel_collision_parts() -> Vec<TriMesh> {
    outer_profile().windows(2).map(|w| lathe(&[(0.0, w[0].1), w[0], w[1], (0.0, w[1].1)], 48)).collect()
}

/// `T_funnel_tip`: origin at the centre of the tip opening, z along the spout axis pointing out of the tip.
pub fn t_funnel_tip() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, FUNNEL_HEIGHT_M)
}

/// `T_funnel_grasp`: the middle of the grasp collar on the axis, z towards the tip.
pub fn t_funnel_grasp() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, 0.093)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Vector3};

    fn radius(p: &Point3<f64>) -> f64 {
        (p.x * p.x + p.y * p.y).sqrt()
    }

    #[test]
    fn funnel_is_a_watertight_shell_with_an_8_mm_tip() {
        let mesh = funnel_mesh();
        assert!(mesh.is_watertight());
        assert!(mesh.signed_volume() > 0.0);
        let tip = t_funnel_tip();
        let at_tip: Vec<f64> =
            mesh.vertices.iter().filter(|p| (p.z - tip.translation.z).abs() < 1e-9).map(radius).collect();
        let outer = at_tip.iter().cloned().fold(0.0, f64::max);
        let inner = at_tip.iter().cloned().fold(1.0, f64::min);
        assert!((outer - 0.008).abs() < 1e-12, "tip outer radius {outer}");
        let wall = outer - inner;
        assert!((wall - FUNNEL_WALL_M).abs() < 5e-5, "tip wall {wall}");
        let (lo, hi) = mesh.aabb().unwrap();
        assert!(lo.z.abs() < 1e-12 && (hi.z - FUNNEL_HEIGHT_M).abs() < 1e-12);
    }

    #[test]
    fn funnel_is_hollow_from_rim_to_tip() {
        let mesh = funnel_mesh();
        // A ray up the axis from below the rim passes out of the tip without touching the wall.
        assert!(mesh.ray_cast(&Point3::new(0.0, 0.0, -0.1), &Vector3::z()).is_none());
        // Wall thickness on the cone, measured along the cone's normal, from outside in.
        let (a, b) = ((FUNNEL_RIM_RADIUS_M, 0.008), (FUNNEL_COLLAR_RADIUS_M, 0.078));
        let mid = Vector2::new((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
        let d = Vector2::new(b.0 - a.0, b.1 - a.1).normalize();
        let n_in = Vector2::new(-d.y, d.x);
        let start = Point3::new(mid.x - 0.01 * n_in.x, 0.0, mid.y - 0.01 * n_in.y);
        let dir = Vector3::new(n_in.x, 0.0, n_in.y);
        let first = mesh.ray_cast(&start, &dir).unwrap();
        let second = mesh.ray_cast(&(first.point + dir * 1e-7), &dir).unwrap();
        assert!((second.t - FUNNEL_WALL_M).abs() < 5e-5, "cone wall {}", second.t);
    }
}
