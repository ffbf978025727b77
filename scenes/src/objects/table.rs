//! The work table: a 0.80 x 1.20 x 0.04 m top on four legs.
//!
//! Table frame: origin on the floor under the centre of the top; z up; the top's long side (1.20 m) along y.
//! The top surface is at z = [`TABLE_HEIGHT_M`]. In the default layout the table frame sits at world
//! (0.75, 0, 0), so the top spans x 0.35..1.15, y −0.60..0.60.

use crate::primitives::cuboid;
use crate::TriMesh;
use nalgebra::{Isometry3, Vector3};

/// Height of the top surface above the floor, metres.
pub const TABLE_HEIGHT_M: f64 = 0.72;
/// Size of the top (x, y, thickness), metres.
pub const TABLE_TOP_SIZE_M: [f64; 3] = [0.80, 1.20, 0.04];
/// Side of the square legs, metres.
const LEG_M: f64 = 0.05;
/// Inset of the legs from the top's edges, metres.
const LEG_INSET_M: f64 = 0.04;

/// The table mesh in the table frame: the top and four legs (closed boxes; the legs reach 5 mm into the top).
pub fn table_mesh() -> TriMesh {
    let [sx, sy, sz] = TABLE_TOP_SIZE_M;
    let mut mesh = cuboid(Vector3::new(sx, sy, sz)).transformed(&Isometry3::translation(
        0.0,
        0.0,
        TABLE_HEIGHT_M - sz / 2.0,
    ));
    let leg_h = TABLE_HEIGHT_M - sz + 0.005;
    for (ix, iy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let x = ix * (sx / 2.0 - LEG_INSET_M - LEG_M / 2.0);
        let y = iy * (sy / 2.0 - LEG_INSET_M - LEG_M / 2.0);
        mesh.append(&cuboid(Vector3::new(LEG_M, LEG_M, leg_h)).transformed(&Isometry3::translation(
            x,
            y,
            leg_h / 2.0,
        )));
    }
    mesh
}

/// `T_table_top`: the centre of the top surface, z up.
pub fn t_table_top() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, TABLE_HEIGHT_M)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_top_is_at_the_layout_height() {
        let mesh = table_mesh();
        assert!(mesh.is_watertight());
        let (lo, hi) = mesh.aabb().unwrap();
        assert!(lo.z.abs() < 1e-12 && (hi.z - 0.72).abs() < 1e-12);
        assert!((hi.x - lo.x - 0.80).abs() < 1e-12 && (hi.y - lo.y - 1.20).abs() < 1e-12);
    }
}
