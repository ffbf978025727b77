//! Objects as rigid bodies: their convex pieces, mass and surface properties, and the hand-made convex
//! decompositions of the concave ones (a bore as a ring of boxes, a funnel as stacked frustum segments).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use scenes::ObjectClass;
use serde::{Deserialize, Serialize};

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
/// that cost the contact queries most and matter least. For clutter, which only rests on and bumps into things.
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
    ConvexPiece::new(Isometry3::identity(), ConvexGeometry::Hull { points })
}
