//! Enclosed volume and centroid.

use super::TriMesh;
use nalgebra::Point3;

impl TriMesh {
    /// Signed enclosed volume in m³ (divergence theorem: the sum of the signed tetrahedra from the origin to
    /// each triangle). Positive for a closed mesh with outward (CCW) winding; meaningless for an open mesh.
    /// Where a mesh is a union of overlapping closed shells the overlap is counted once per shell.
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = [t[0], t[1], t[2]].map(|i| self.vertices[i as usize].coords);
                a.dot(&b.cross(&c))
            })
            .sum::<f64>()
            / 6.0
    }

    /// Centroid of the enclosed volume (uniform density), in the mesh frame; `None` when the signed volume is
    /// (numerically) zero.
    pub fn volume_centroid(&self) -> Option<Point3<f64>> {
        let mut sum = nalgebra::Vector3::zeros();
        let mut vol6 = 0.0;
        for t in &self.triangles {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| self.vertices[i as usize].coords);
            let v = a.dot(&b.cross(&c));
            vol6 += v;
            sum += v * (a + b + c) / 4.0;
        }
        if vol6.abs() < 1e-15 {
            None
        } else {
            Some(Point3::from(sum / vol6))
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::primitives::{cuboid, cylinder};
    use nalgebra::{Isometry3, Vector3};

    #[test]
    fn box_volume_and_centroid() {
        let mesh = cuboid(Vector3::new(0.2, 0.3, 0.4)).transformed(&Isometry3::translation(1.0, 2.0, 3.0));
        assert!((mesh.signed_volume() - 0.024).abs() < 1e-12);
        let c = mesh.volume_centroid().unwrap();
        assert!((c.coords - Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-12);
        assert!((mesh.flipped().signed_volume() + 0.024).abs() < 1e-12);
    }

    #[test]
    fn cylinder_volume_converges_to_pi_r2_h() {
        let mesh = cylinder(0.1, 0.5, 256);
        let exact = std::f64::consts::PI * 0.01 * 0.5;
        // A 256-gon's area is (256/2π) sin(2π/256) ≈ 0.9999 of the circle.
        assert!((mesh.signed_volume() - exact).abs() / exact < 2e-4);
    }
}
