//! Convex decompositions of the scene objects, made from their known geometry (the constants and frames the
//! `scenes` crate builds its meshes from), so that the millimetre clearances of the task survive:
//!
//! - engine: crankcase (hull of the mesh below the crankcase top), barrel and head (hull of the mesh in
//!   front of the filler neck), the neck's flared foot below the bore floor (a hull of rings), and the bore
//!   wall as a ring of boxes whose inner faces are tangent to the 11.5 mm port radius;
//! - cap: the plug and the knurled grip as two cylinders;
//! - funnel: the bowl as a thin conical shell of wedges, the collar (a prism with flats under the pads),
//!   taper and spout as solid pieces (their outer surfaces are what touches anything);
//! - table: its top slab; everything else: the hull of its mesh's support points in 64 directions, its faces
//!   cut to four vertices (parry's contact polygon).

use nalgebra::{Isometry3, Point3, Vector3};
use scenes::objects::{cap, engine, funnel, table, ObjectKind};

use super::objects::{bore_ring, conical_shell, reduced_hull_piece, REDUCED_HULL_DIRECTIONS};
use super::shapes::{ConvexGeometry, ConvexPiece};

/// Boxes around the fill-port bore.
pub const PORT_RING_SEGMENTS: usize = 32;
/// Wedges of the funnel's conical bowl.
pub const FUNNEL_BOWL_SEGMENTS: usize = 16;

/// Rings of a solid of revolution about z: hull of circles (r, z) with `segments` points each.
fn revolved_hull(t: &Isometry3<f64>, rings: &[(f64, f64)], segments: usize) -> ConvexPiece {
    let mut points = Vec::with_capacity(rings.len() * segments);
    for &(r, z) in rings {
        for i in 0..segments {
            let a = 2.0 * std::f64::consts::PI * i as f64 / segments as f64;
            points.push(Point3::new(r * a.cos(), r * a.sin(), z));
        }
    }
    ConvexPiece::new(*t, ConvexGeometry::Hull { points })
}

/// Convex pieces of an object of `kind`, in the object frame.
pub fn pieces_for(kind: &ObjectKind) -> Vec<ConvexPiece> {
    match kind {
        ObjectKind::Engine => engine_pieces(),
        ObjectKind::Cap => cap_pieces(),
        ObjectKind::Funnel => funnel_pieces(),
        ObjectKind::Table => {
            let [sx, sy, sz] = table::TABLE_TOP_SIZE_M;
            vec![ConvexPiece::new(
                Isometry3::translation(0.0, 0.0, table::TABLE_HEIGHT_M - 0.5 * sz),
                ConvexGeometry::Box { half_extents: Vector3::new(0.5 * sx, 0.5 * sy, 0.5 * sz) },
            )]
        }
        other => vec![reduced_hull_piece(&other.mesh(), REDUCED_HULL_DIRECTIONS)],
    }
}

/// The engine (engine frame).
pub fn engine_pieces() -> Vec<ConvexPiece> {
    let mesh = engine::engine_mesh();
    let t_port = engine::t_engine_port();
    let port = t_port.translation.vector;
    // The crankcase top is 50 mm below the rim; the neck rises from 5 mm below that.
    let crankcase_top = port.z - 0.050;
    let mut pieces = Vec::new();
    let below: Vec<Point3<f64>> =
        mesh.vertices.iter().filter(|p| p.z <= crankcase_top + 1e-6).copied().collect();
    pieces.push(ConvexPiece::new(Isometry3::identity(), ConvexGeometry::Hull { points: below }));
    // Everything above the crankcase in front of the neck (a half-space, so the hull stays clear of the port).
    let front: Vec<Point3<f64>> =
        mesh.vertices.iter().filter(|p| p.z > crankcase_top + 1e-6 && p.x > port.x + 0.03).copied().collect();
    if front.len() >= 4 {
        pieces.push(ConvexPiece::new(Isometry3::identity(), ConvexGeometry::Hull { points: front }));
    }
    // The neck: solid foot from its base up to the bore floor, then the bore wall.
    let z_base = crankcase_top - 0.005;
    let floor = port.z - engine::PORT_DEPTH_M;
    let foot = [
        (0.024, z_base),
        (0.024, z_base + 0.005),
        (0.020, z_base + 0.008),
        (0.016, z_base + 0.012),
        (0.0158, floor),
    ];
    pieces.push(revolved_hull(&Isometry3::translation(port.x, port.y, 0.0), &foot, 48));
    let outer = 0.0155;
    pieces.extend(bore_ring(&t_port, engine::PORT_RADIUS_M, outer, engine::PORT_DEPTH_M, PORT_RING_SEGMENTS));
    pieces
}

/// The cap (cap frame: origin on the seating face, plug below, grip above).
pub fn cap_pieces() -> Vec<ConvexPiece> {
    // Polyhedra rather than parry cylinders: the grip's knurl ridges are the vertices of a CAP_KNURLS-gon at
    // the grip radius (what the pads touch), and polyhedral contacts stay robust when a pad presses hard.
    let id = Isometry3::identity();
    vec![
        revolved_hull(
            &id,
            &[(cap::CAP_PLUG_RADIUS_M, -cap::CAP_PLUG_LENGTH_M), (cap::CAP_PLUG_RADIUS_M, 0.0)],
            48,
        ),
        revolved_hull(
            &id,
            &[(cap::CAP_GRIP_RADIUS_M, 0.0), (cap::CAP_GRIP_RADIUS_M, cap::CAP_GRIP_HEIGHT_M)],
            cap::CAP_KNURLS,
        ),
    ]
}

/// Sides of the funnel collar's collision prism: flat faces 5.1 mm wide.
pub const FUNNEL_COLLAR_SIDES: usize = 24;

/// The funnel's grasp collar from `z0` to `z1` (m): a [`FUNNEL_COLLAR_SIDES`]-sided prism whose flat faces
/// touch `radius` (its edges stand 0.17 mm proud) and are centred on the funnel frame's ±x and ±y axes, where
/// a side grasp's pads close.
///
/// A flat rigid pad on a rigid cylinder touches along one line: the manifold holds a few points on that line,
/// they come and go as the funnel rolls by a hair, and the held funnel pivots between the pads about the pad
/// normal (insertion trials dropped the funnel tens of millimetres during fast approach moves while the
/// friction forces sat at the cone's edge). The 2F-85's silicone pads conform to the round collar over a
/// patch a few millimetres wide (2·√(2·R·δ) ≈ 5.6 mm at R = 19.5 mm and δ = 0.2 mm of compression); a flat
/// face of that width under each pad gives rapier the patch: a four-point manifold spanning the pad's
/// 22 mm along the axis and 5 mm across it, with the torsional grip a real pad has.
fn collar_prism(z0: f64, z1: f64, radius: f64) -> ConvexPiece {
    let n = FUNNEL_COLLAR_SIDES;
    let half = std::f64::consts::PI / n as f64;
    let r_vertex = radius / half.cos();
    let mut points = Vec::with_capacity(2 * n);
    for z in [z0, z1] {
        for i in 0..n {
            // Vertices half a side off the axes, so faces (not edges) face ±x and ±y.
            let a = 2.0 * half * i as f64 + half;
            points.push(Point3::new(r_vertex * a.cos(), r_vertex * a.sin(), z));
        }
    }
    ConvexPiece::new(Isometry3::identity(), ConvexGeometry::Hull { points })
}

/// The funnel (funnel frame: rim on z = 0, tip up at [`funnel::FUNNEL_HEIGHT_M`]).
pub fn funnel_pieces() -> Vec<ConvexPiece> {
    let w = funnel::FUNNEL_WALL_M;
    let rim = funnel::FUNNEL_RIM_RADIUS_M;
    let collar = funnel::FUNNEL_COLLAR_RADIUS_M;
    let tip = funnel::FUNNEL_TIP_OUTER_RADIUS_M;
    let id = Isometry3::identity();
    let mut pieces = Vec::new();
    // Rim band and bowl as thin shells (inner surface offset inwards by the wall).
    pieces.extend(conical_shell(&id, (0.0, rim - w), (0.008, rim - w), w, FUNNEL_BOWL_SEGMENTS));
    pieces.extend(conical_shell(&id, (0.008, rim - w), (0.078, collar - w), w, FUNNEL_BOWL_SEGMENTS));
    pieces.push(collar_prism(0.078, 0.108, collar));
    pieces.push(revolved_hull(&id, &[(collar, 0.108), (0.0105, 0.118)], 48));
    pieces.push(revolved_hull(&id, &[(0.0105, 0.118), (tip, funnel::FUNNEL_HEIGHT_M)], 48));
    pieces
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn port_bore_is_free_to_its_radius_and_walled_beyond() {
        let pieces = engine_pieces();
        let t_port = engine::t_engine_port();
        // A point inside the bore (r < 11.5 mm, 10 mm deep) is outside every piece; one in the wall is inside one.
        let inside = |p: Point3<f64>| {
            pieces.iter().any(|piece| {
                let (pose, shape) = piece.to_rapier().unwrap();
                let q = super::super::convert::point_to_rapier(&p);
                shape.contains_point(&pose, q)
            })
        };
        for k in 0..36 {
            let a = k as f64 * 10f64.to_radians();
            let free = t_port * Point3::new(0.01145 * a.cos(), 0.01145 * a.sin(), -0.010);
            assert!(!inside(free), "bore blocked at angle {k}0°");
            let wall = t_port * Point3::new(0.0135 * a.cos(), 0.0135 * a.sin(), -0.010);
            assert!(inside(wall), "no wall at angle {k}0°");
        }
        assert!(inside(t_port * Point3::new(0.0, 0.0, -engine::PORT_DEPTH_M - 0.002)), "no bore floor");
    }

    #[test]
    fn clutter_hulls_touch_with_whole_faces() {
        // Every face of a clutter hull has at most four vertices (parry's contact polygon), and the wrench's
        // flat underside still spans most of its length (the largest quad inside the outline: 85 %).
        let length = 0.2;
        for kind in [
            ObjectKind::Wrench { length },
            ObjectKind::OilBottle,
            ObjectKind::Box { size: [0.06, 0.04, 0.05] },
            ObjectKind::Rag { size: 0.12, seed: 0 },
        ] {
            let pieces = pieces_for(&kind);
            for piece in &pieces {
                let (_, shape) = piece.to_rapier().unwrap();
                let poly = shape.as_convex_polyhedron().unwrap();
                let most = poly.faces().iter().map(|f| f.num_vertices_or_edges).max().unwrap();
                assert!(
                    most as usize <= super::super::objects::CONTACT_FACE_VERTICES,
                    "{kind:?}: a {most}-gon"
                );
            }
            if let ObjectKind::Wrench { .. } = kind {
                let ConvexGeometry::Hull { points } = &pieces[0].geometry else { panic!("not a hull") };
                let bottom: Vec<f64> = points.iter().filter(|p| p.z < 1e-9).map(|p| p.x).collect();
                let span = bottom.iter().cloned().fold(f64::MIN, f64::max)
                    - bottom.iter().cloned().fold(f64::MAX, f64::min);
                assert!(span > 0.8 * length, "underside spans {span} m of {length} m");
            }
        }
    }

    #[test]
    fn funnel_collar_has_flats_at_its_radius_under_the_pads() {
        let collar = &funnel_pieces()[2 * FUNNEL_BOWL_SEGMENTS];
        let (pose, shape) = collar.to_rapier().unwrap();
        let r = funnel::FUNNEL_COLLAR_RADIUS_M;
        let at = |x: f64, y: f64| {
            let p = super::super::convert::point_to_rapier(&Point3::new(x, y, 0.093));
            shape.contains_point(&pose, p)
        };
        for (ux, uy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
            // On the ±x, ±y axes the surface is a face at the collar radius ...
            assert!(at(ux * (r - 5e-5), uy * (r - 5e-5)), "face inside the radius at ({ux}, {uy})");
            assert!(!at(ux * (r + 5e-5), uy * (r + 5e-5)), "face beyond the radius at ({ux}, {uy})");
            // ... flat across the pad: 2.5 mm to the side it is still at the same distance from the axis.
            let (tx, ty) = (-uy * 0.0025, ux * 0.0025);
            assert!(at(ux * (r - 5e-5) + tx, uy * (r - 5e-5) + ty), "not flat at ({ux}, {uy})");
            assert!(!at(ux * (r + 5e-5) + tx, uy * (r + 5e-5) + ty), "not flat at ({ux}, {uy})");
        }
    }
}
