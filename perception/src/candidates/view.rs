//! Viewing directions around an object and the camera orientations that look along them.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use serde::{Deserialize, Serialize};

/// A direction from which an object is seen, in the object frame: the camera sits along
/// `(cos el cos az, cos el sin az, sin el)` from the object's centre, looks at the centre, and is rolled by
/// `roll_rad` about its optical axis from "object up appears up in the image".
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewDirection {
    /// Azimuth about the object's up axis, radians.
    pub azimuth_rad: f64,
    /// Elevation above the object's horizontal plane, radians.
    pub elevation_rad: f64,
    /// Roll about the optical axis, radians.
    pub roll_rad: f64,
}

impl ViewDirection {
    /// Unit vector from the object's centre toward the camera, in the object frame, for an object whose up axis
    /// is +z.
    pub fn toward_camera(&self) -> Vector3<f64> {
        let (se, ce) = self.elevation_rad.sin_cos();
        let (sa, ca) = self.azimuth_rad.sin_cos();
        Vector3::new(ce * ca, ce * sa, se)
    }
}

/// Rotation `R_frame_view` of an optical camera (x right, y down, z forward) whose optical axis is `forward`
/// (in some frame) and whose image "up" is as close as possible to `up` (same frame). Falls back to another up
/// when the two are parallel.
pub fn look_at_rotation(forward: &Vector3<f64>, up: &Vector3<f64>) -> Rotation3<f64> {
    let z = forward.normalize();
    let mut down = -up + z * up.dot(&z);
    if down.norm() < 1e-9 {
        let alt = if z.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        down = -alt + z * alt.dot(&z);
    }
    let y = down.normalize();
    let x = y.cross(&z);
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]))
}

/// Rotation about the optical (z) axis of a view.
pub(crate) fn roll(roll_rad: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Unit::new_unchecked(Vector3::z()), roll_rad)
}
