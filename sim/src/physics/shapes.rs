//! Convex collision pieces: the only geometry the physics world is built from.
//!
//! Concave objects (the engine's fill port, the funnel) are described as several convex pieces; see
//! [`crate::physics::objects`] for how those pieces are made from the known object geometry.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use rapier3d_f64::geometry::SharedShape;
use serde::{Deserialize, Serialize};

use super::convert::{iso_to_rapier, point_to_rapier};

/// One convex primitive, in its own frame (metres).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ConvexGeometry {
    /// Box centred at the origin with half edge lengths along x, y, z.
    Box {
        /// Half extents (m).
        half_extents: Vector3<f64>,
    },
    /// Cylinder along z, centred at the origin.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Half length along z (m).
        half_length: f64,
    },
    /// Sphere at the origin.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// Capsule along z: segment from -half_length to +half_length, swept by `radius`.
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Half length of the segment (m).
        half_length: f64,
    },
    /// Convex hull of points (m).
    Hull {
        /// The points; their hull is the shape.
        points: Vec<Point3<f64>>,
    },
}

/// A convex piece placed in a body frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvexPiece {
    /// Pose of the piece frame in the body frame.
    pub t_body_piece: Isometry3<f64>,
    /// The primitive.
    pub geometry: ConvexGeometry,
}

impl ConvexPiece {
    /// A piece at `t_body_piece`.
    pub fn new(t_body_piece: Isometry3<f64>, geometry: ConvexGeometry) -> Self {
        Self { t_body_piece, geometry }
    }

    /// This piece moved by `t` (its pose becomes `t * t_body_piece`).
    pub fn transformed(&self, t: &Isometry3<f64>) -> Self {
        Self { t_body_piece: t * self.t_body_piece, geometry: self.geometry.clone() }
    }

    /// The rapier shape and its pose in the body frame. `None` for a degenerate hull.
    pub fn to_rapier(&self) -> Option<(rapier3d_f64::math::Pose, SharedShape)> {
        // parry's cylinders and their axis run along y; ours along z, so rotate y onto z.
        let y_to_z = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
        let (pose, shape) = match &self.geometry {
            ConvexGeometry::Box { half_extents } => {
                (self.t_body_piece, SharedShape::cuboid(half_extents.x, half_extents.y, half_extents.z))
            }
            ConvexGeometry::Cylinder { radius, half_length } => {
                (self.t_body_piece * y_to_z, SharedShape::cylinder(*half_length, *radius))
            }
            ConvexGeometry::Sphere { radius } => (self.t_body_piece, SharedShape::ball(*radius)),
            ConvexGeometry::Capsule { radius, half_length } => {
                (self.t_body_piece, SharedShape::capsule_z(*half_length, *radius))
            }
            ConvexGeometry::Hull { points } => {
                let pts: Vec<_> = points.iter().map(point_to_rapier).collect();
                (self.t_body_piece, SharedShape::convex_hull(&pts)?)
            }
        };
        Some((iso_to_rapier(&pose), shape))
    }

    /// Volume of the piece (m³); hulls are measured by parry.
    pub fn volume(&self) -> f64 {
        match &self.geometry {
            ConvexGeometry::Box { half_extents } => 8.0 * half_extents.x * half_extents.y * half_extents.z,
            ConvexGeometry::Cylinder { radius, half_length } => {
                std::f64::consts::PI * radius * radius * 2.0 * half_length
            }
            ConvexGeometry::Sphere { radius } => 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3),
            ConvexGeometry::Capsule { radius, half_length } => {
                std::f64::consts::PI * radius * radius * 2.0 * half_length
                    + 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)
            }
            ConvexGeometry::Hull { .. } => {
                self.to_rapier().map(|(_, s)| s.mass_properties(1.0).mass()).unwrap_or(0.0)
            }
        }
    }
}
