//! Objects as rigid bodies: their convex pieces, mass and surface properties, and the hand-made convex
//! decompositions of the concave ones (a bore as a ring of boxes, a funnel as stacked frustum segments).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use scenes::ObjectClass;
use serde::{Deserialize, Serialize};

use super::convert::{point_from_rapier, point_to_rapier, vec_from_rapier};
use super::error::PhysicsError;
use super::shapes::{ConvexGeometry, ConvexPiece};

/// An object ready to become a rapier body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectSpec {
    /// Unique name in the scene.
    pub name: String,
    /// Semantic class.
    pub class: ObjectClass,
    /// Initial pose of the object frame in the world.
    pub t_world_object: Isometry3<f64>,
    /// Mass (kg); ignored for static objects. The inertia follows from the pieces at uniform density.
    pub mass_kg: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Restitution (0..1).
    pub restitution: f64,
    /// Fixed in the world (the table).
    pub is_static: bool,
    /// Convex pieces in the object frame.
    pub pieces: Vec<ConvexPiece>,
}

impl ObjectSpec {
    /// Checks the numbers; the error names the object and the field.
    pub fn validate(&self) -> Result<(), PhysicsError> {
        let err = |message: String| PhysicsError::Object { object: self.name.clone(), message };
        if self.pieces.is_empty() {
            return Err(err("no collision pieces".into()));
        }
        if !self.is_static && (self.mass_kg.is_nan() || self.mass_kg <= 0.0 || self.mass_kg.is_infinite()) {
            return Err(err(format!("mass_kg = {} (must be > 0)", self.mass_kg)));
        }
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return Err(err(format!("friction = {}", self.friction)));
        }
        if !(0.0..=1.0).contains(&self.restitution) {
            return Err(err(format!("restitution = {} (0..1)", self.restitution)));
        }
        Ok(())
    }
}

/// A straight tube wall (a bore) as `segments` boxes around the z axis of `t_body_bore`, from z = 0 down to
/// z = -depth, inner faces tangent to `inner_radius`, reaching out to `outer_radius`. Its mouth (the rim) is
/// at z = 0. A polygon with its faces tangent to the circle leaves the full radius free everywhere.
pub fn bore_ring(
    t_body_bore: &Isometry3<f64>,
    inner_radius: f64,
    outer_radius: f64,
    depth: f64,
    segments: usize,
) -> Vec<ConvexPiece> {
    let half_angle = std::f64::consts::PI / segments as f64;
    let radial = outer_radius - inner_radius;
    // Tangential half width at the outer radius so neighbouring boxes overlap and leave no gaps.
    let half_width = outer_radius * half_angle.tan();
    (0..segments)
        .map(|i| {
            let a = 2.0 * half_angle * i as f64;
            let centre = Vector3::new(a.cos(), a.sin(), 0.0) * (inner_radius + radial * 0.5);
            let t = Isometry3::from_parts(
                Translation3::from(centre + Vector3::new(0.0, 0.0, -depth * 0.5)),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a),
            );
            ConvexPiece::new(
                t_body_bore * t,
                ConvexGeometry::Box { half_extents: Vector3::new(radial * 0.5, half_width, depth * 0.5) },
            )
        })
        .collect()
}

/// A thin conical shell (a funnel bowl) around the z axis of `t_body_cone`, from radius `r0` at z = `z0` to `r1`
/// at z = `z1`, wall `thickness`, as `segments` convex wedges (each the hull of its 8 corners).
pub fn conical_shell(
    t_body_cone: &Isometry3<f64>,
    (z0, r0): (f64, f64),
    (z1, r1): (f64, f64),
    thickness: f64,
    segments: usize,
) -> Vec<ConvexPiece> {
    let step = 2.0 * std::f64::consts::PI / segments as f64;
    // Outward normal offset of the wall in the (r, z) plane.
    let (dr, dz) = (r1 - r0, z1 - z0);
    let len = (dr * dr + dz * dz).sqrt();
    let (nr, nz) = (dz / len * thickness, -dr / len * thickness);
    (0..segments)
        .map(|i| {
            let (a, b) = (step * i as f64, step * (i + 1) as f64);
            let mut points = Vec::with_capacity(8);
            for ang in [a, b] {
                let (c, s) = (ang.cos(), ang.sin());
                for (r, z) in [(r0, z0), (r1, z1), (r0 + nr, z0 + nz), (r1 + nr, z1 + nz)] {
                    points.push(Point3::new(r * c, r * s, z));
                }
            }
            ConvexPiece::new(*t_body_cone, ConvexGeometry::Hull { points })
        })
        .collect()
}

/// The convex hull of a mesh as one piece (for objects that are convex or nearly so).
pub fn hull_piece(mesh: &scenes::TriMesh) -> ConvexPiece {
    ConvexPiece::new(Isometry3::identity(), ConvexGeometry::Hull { points: mesh.vertices.clone() })
}

/// Directions of [`reduced_hull_piece`]'s support points.
pub const REDUCED_HULL_DIRECTIONS: usize = 64;

/// The hull of a mesh's support points in `directions` directions spread evenly over the sphere (a Fibonacci
/// lattice): at most `directions` vertices, inside the full hull and touching it in every one of those
/// directions. A box keeps its eight corners; a smooth or crumpled mesh (a bottle, a rag) loses the vertices
/// that cost the contact queries most and matter least. Faces are then cut to four vertices ([`quad_faced`]) so
/// that the object rests on its whole underside. For clutter, which only rests on and bumps into things.
pub fn reduced_hull_piece(mesh: &scenes::TriMesh, directions: usize) -> ConvexPiece {
    let n = directions.max(4);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut chosen: Vec<usize> = Vec::with_capacity(n);
    for i in 0..n {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let a = golden * i as f64;
        let d = Vector3::new(r * a.cos(), r * a.sin(), z);
        let best = mesh
            .vertices
            .iter()
            .enumerate()
            .max_by(|(_, p), (_, q)| p.coords.dot(&d).total_cmp(&q.coords.dot(&d)))
            .map(|(k, _)| k);
        if let Some(k) = best {
            if !chosen.contains(&k) {
                chosen.push(k);
            }
        }
    }
    let points: Vec<Point3<f64>> = chosen.iter().map(|&k| mesh.vertices[k]).collect();
    if points.len() < 4 {
        return hull_piece(mesh);
    }
    ConvexPiece::new(Isometry3::identity(), ConvexGeometry::Hull { points: quad_faced(points) })
}

/// Most vertices of one hull face that parry (0.31) uses when two hulls touch face to face: it takes a face's
/// first four vertices as the contact polygon, so a flat face with more (the 23-gon under a wrench) touches
/// the table only at one end, and the object rocks on it and walks (10 mm in 3 s, never asleep).
pub const CONTACT_FACE_VERTICES: usize = 4;

/// Rounds of [`quad_faced`] before it gives up and keeps what it has.
const QUAD_FACED_ROUNDS: usize = 8;

/// The hull vertices of `points`, less those that leave a face with more than [`CONTACT_FACE_VERTICES`]: each
/// such face keeps the four of its vertices spanning the largest quadrilateral (a flat bottom becomes the
/// largest quad inside it, so the object rests on its whole footprint), repeated until every face has four or
/// fewer. The hull only shrinks. Returns `points` unchanged when parry builds no hull from them.
pub fn quad_faced(points: Vec<Point3<f64>>) -> Vec<Point3<f64>> {
    let mut pts = points;
    for _ in 0..QUAD_FACED_ROUNDS {
        let rapier_pts: Vec<_> = pts.iter().map(point_to_rapier).collect();
        let Some(shape) = rapier3d_f64::geometry::SharedShape::convex_hull(&rapier_pts) else { return pts };
        let Some(poly) = shape.as_convex_polyhedron() else { return pts };
        let hull: Vec<Point3<f64>> = poly.points().iter().map(|p| point_from_rapier(*p)).collect();
        let mut drop = vec![false; hull.len()];
        let mut too_big = false;
        for face in poly.faces() {
            let (first, n) = (face.first_vertex_or_edge as usize, face.num_vertices_or_edges as usize);
            if n <= CONTACT_FACE_VERTICES {
                continue;
            }
            too_big = true;
            let ids: Vec<usize> =
                poly.vertices_adj_to_face()[first..first + n].iter().map(|&v| v as usize).collect();
            let keep = largest_quad(&ids, &hull, &vec_from_rapier(face.normal));
            for id in ids {
                if !keep.contains(&id) {
                    drop[id] = true;
                }
            }
        }
        if !too_big {
            return hull;
        }
        let kept: Vec<Point3<f64>> = hull.iter().zip(&drop).filter(|(_, d)| !**d).map(|(p, _)| *p).collect();
        if kept.len() < 4 {
            return hull;
        }
        pts = kept;
    }
    pts
}

/// The four of a planar convex face's vertices (`ids` into `points`, any order; face normal `normal`) that
/// span the largest quadrilateral.
fn largest_quad(ids: &[usize], points: &[Point3<f64>], normal: &Vector3<f64>) -> [usize; 4] {
    // Order the vertices around the face's centroid.
    let c = ids.iter().map(|&i| points[i].coords).sum::<Vector3<f64>>() / ids.len() as f64;
    let u = (points[ids[0]].coords - c).normalize();
    let v = normal.cross(&u);
    let mut ring: Vec<(f64, usize)> = ids
        .iter()
        .map(|&i| {
            let d = points[i].coords - c;
            (d.dot(&v).atan2(d.dot(&u)), i)
        })
        .collect();
    ring.sort_by(|a, b| a.0.total_cmp(&b.0));
    let q: Vec<Vector3<f64>> = ring.iter().map(|&(_, i)| points[i].coords).collect();
    let tri = |a: usize, b: usize, c: usize| 0.5 * (q[b] - q[a]).cross(&(q[c] - q[a])).dot(normal);
    let n = q.len();
    // Quad (a, b, c, d) in ring order = triangle (a, b, c) + triangle (a, c, d); for each diagonal a-c the
    // best b and d are independent.
    let mut best = (f64::NEG_INFINITY, [0, 1, 2, 3]);
    for a in 0..n {
        for c in a + 2..n {
            let Some((ab, b)) = (a + 1..c).map(|b| (tri(a, b, c), b)).max_by(|x, y| x.0.total_cmp(&y.0))
            else {
                continue;
            };
            let Some((ad, d)) = (c + 1..n).map(|d| (tri(a, c, d), d)).max_by(|x, y| x.0.total_cmp(&y.0))
            else {
                continue;
            };
            if ab + ad > best.0 {
                best = (ab + ad, [a, b, c, d]);
            }
        }
    }
    best.1.map(|k| ring[k].1)
}
