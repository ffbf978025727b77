//! Oriented footprints (2-D boxes in the world x-y plane with a z range) for collision-free placement.

use crate::TriMesh;
use nalgebra::{Isometry3, Point3, Vector2};

/// An oriented rectangle in world x-y with a vertical extent: what an object occupies above the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// Centre, world x-y, metres.
    pub centre: Vector2<f64>,
    /// Half extents along the rectangle's own axes, metres.
    pub half: Vector2<f64>,
    /// Rotation of the rectangle's first axis from world x, radians.
    pub yaw: f64,
    /// World z range (min, max), metres.
    pub z: (f64, f64),
}

impl Footprint {
    /// The footprint of `mesh` (object frame) posed at `T_world_object = Translation * Rz(yaw)`: the
    /// object-frame bounding box turned by yaw (tight for objects standing upright).
    pub fn of_yawed(mesh: &TriMesh, t_world_object: &Isometry3<f64>, yaw: f64) -> Footprint {
        let (lo, hi) = mesh.aabb().unwrap_or((Point3::origin(), Point3::origin()));
        let c = t_world_object * Point3::from((lo.coords + hi.coords) / 2.0);
        Footprint {
            centre: Vector2::new(c.x, c.y),
            half: Vector2::new((hi.x - lo.x) / 2.0, (hi.y - lo.y) / 2.0),
            yaw,
            z: (t_world_object.translation.z + lo.z, t_world_object.translation.z + hi.z),
        }
    }

    /// The world-axis-aligned bounding box of the posed mesh (for objects in arbitrary orientations).
    pub fn of_world_aabb(mesh: &TriMesh, t_world_object: &Isometry3<f64>) -> Footprint {
        let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        for p in &mesh.vertices {
            let q = t_world_object * p;
            lo = lo.inf(&q);
            hi = hi.sup(&q);
        }
        if mesh.vertices.is_empty() {
            lo = Point3::from(t_world_object.translation.vector);
            hi = lo;
        }
        Footprint {
            centre: Vector2::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0),
            half: Vector2::new((hi.x - lo.x) / 2.0, (hi.y - lo.y) / 2.0),
            yaw: 0.0,
            z: (lo.z, hi.z),
        }
    }

    fn axes(&self) -> [Vector2<f64>; 2] {
        let (s, c) = self.yaw.sin_cos();
        [Vector2::new(c, s), Vector2::new(-s, c)]
    }

    /// The four corners, world x-y.
    pub fn corners(&self) -> [Vector2<f64>; 4] {
        let [u, v] = self.axes();
        let (a, b) = (u * self.half.x, v * self.half.y);
        [self.centre + a + b, self.centre - a + b, self.centre - a - b, self.centre + a - b]
    }

    /// True when the two footprints come closer than `margin` metres in x-y (separating-axis test on the
    /// rectangles grown by margin/2 each) and their z ranges overlap by more than 1 mm (objects resting
    /// on a surface touch it without colliding).
    pub fn collides(&self, other: &Footprint, margin: f64) -> bool {
        if self.z.1 <= other.z.0 + 1e-3 || other.z.1 <= self.z.0 + 1e-3 {
            return false;
        }
        let d = other.centre - self.centre;
        let (ha, hb) = (self.half.add_scalar(margin / 2.0), other.half.add_scalar(margin / 2.0));
        let (aa, ab) = (self.axes(), other.axes());
        for axis in aa.iter().chain(ab.iter()) {
            let ra = ha.x * aa[0].dot(axis).abs() + ha.y * aa[1].dot(axis).abs();
            let rb = hb.x * ab[0].dot(axis).abs() + hb.y * ab[1].dot(axis).abs();
            if d.dot(axis).abs() > ra + rb {
                return false;
            }
        }
        true
    }

    /// True when all corners lie inside the axis-aligned x-y bounds of `outer`.
    pub fn inside(&self, outer: &Footprint) -> bool {
        let lo = outer.centre - outer.half;
        let hi = outer.centre + outer.half;
        self.corners().iter().all(|c| c.x >= lo.x && c.x <= hi.x && c.y >= lo.y && c.y <= hi.y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fp(x: f64, y: f64, hx: f64, hy: f64, yaw: f64) -> Footprint {
        Footprint { centre: Vector2::new(x, y), half: Vector2::new(hx, hy), yaw, z: (0.0, 1.0) }
    }

    #[test]
    fn separating_axes_and_margins() {
        let a = fp(0.0, 0.0, 1.0, 0.1, 0.0);
        assert!(a.collides(&fp(1.5, 0.0, 0.6, 0.1, 0.0), 0.0));
        assert!(!a.collides(&fp(1.7, 0.0, 0.6, 0.1, 0.0), 0.0));
        assert!(a.collides(&fp(1.7, 0.0, 0.6, 0.1, 0.0), 0.2));
        // A thin bar turned 45° past the corner of another: the bounding boxes overlap, the bars do not.
        assert!(!a.collides(&fp(1.3, 0.4, 0.5, 0.05, -std::f64::consts::FRAC_PI_4), 0.0));
        assert!(a.collides(&fp(1.2, 0.4, 0.5, 0.05, std::f64::consts::FRAC_PI_4), 0.0));
        // Resting on top is not a collision.
        let mut above = fp(0.0, 0.0, 1.0, 1.0, 0.0);
        above.z = (1.0, 2.0);
        assert!(!a.collides(&above, 0.0));
        assert!(fp(0.0, 0.0, 0.1, 0.1, 0.3).inside(&fp(0.0, 0.0, 1.0, 1.0, 0.0)));
        assert!(!fp(0.95, 0.0, 0.1, 0.1, 0.0).inside(&fp(0.0, 0.0, 1.0, 1.0, 0.0)));
    }
}
