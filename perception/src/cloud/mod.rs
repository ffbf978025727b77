//! Point clouds: depth images to points registered into the RGB camera, crops by label, down-sampling,
//! outlier removal and PLY export.

mod cluster;
mod crop;
mod depth;
mod error;
pub(crate) mod normals;
mod outliers;
mod ply;
mod view;
mod voxel;

pub use cluster::{euclidean_clusters, main_part, MainPartParams};
pub use crop::{crop_label, split_by_label, LabelCrops};
pub use depth::{DepthParams, DepthProjector, NanPolicy};
pub use error::CloudError;
pub use normals::{estimate_normals, NormalParams};
pub use outliers::{remove_statistical_outliers, OutlierParams};
pub use ply::{write_ply, write_ply_file};
pub use view::{FieldOfView, ViewCameraPose};
pub use voxel::voxel_downsample;

use nalgebra::{Point3, Unit, Vector3};
use serde::{Deserialize, Serialize};

/// Where a cloud was seen from, in the cloud's own frame: the sensor origin and the direction that appears as
/// "up" in its image. Registration uses it to turn a candidate's viewing direction into an initial pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Viewpoint {
    /// Sensor origin in the cloud frame, metres.
    pub origin: Point3<f64>,
    /// Unit vector, in the cloud frame, that is "up" in the sensor's image (for an optical camera frame with no
    /// roll that is -y; for a world-frame fused cloud it is +z).
    pub up: Unit<Vector3<f64>>,
    /// The field of view the points were measured in, in the cloud frame, when known (a single frame's
    /// cameras; a fused map has none: it holds what many views saw).
    #[serde(default)]
    pub field_of_view: Option<FieldOfView>,
}

impl Viewpoint {
    /// The viewpoint of a cloud expressed in an optical camera frame (x right, y down, z forward): the origin,
    /// with -y up.
    pub fn optical_camera() -> Self {
        Self { origin: Point3::origin(), up: Unit::new_unchecked(-Vector3::y()), field_of_view: None }
    }
}

impl Default for Viewpoint {
    fn default() -> Self {
        Self::optical_camera()
    }
}

/// A point cloud: positions in metres in one frame (documented by whoever makes it), optional unit normals and
/// per-point label ids (see `scenes::ObjectClass::id`), and the viewpoint it was seen from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointCloud {
    /// Positions, metres.
    pub points: Vec<Point3<f64>>,
    /// Unit normals, one per point, same frame as `points`, when known.
    pub normals: Option<Vec<Vector3<f64>>>,
    /// Label ids, one per point, when known.
    pub labels: Option<Vec<u8>>,
    /// Where the cloud was seen from.
    pub viewpoint: Viewpoint,
}

impl PointCloud {
    /// A cloud of bare points seen from an optical camera at the origin.
    pub fn from_points(points: Vec<Point3<f64>>) -> Self {
        Self { points, ..Default::default() }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when the cloud has no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Mean of the points; `None` for an empty cloud.
    pub fn centroid(&self) -> Option<Point3<f64>> {
        if self.points.is_empty() {
            return None;
        }
        let sum = self.points.iter().fold(Vector3::zeros(), |acc, p| acc + p.coords);
        Some(Point3::from(sum / self.points.len() as f64))
    }

    /// Checks that every point (and normal) is finite and that the optional arrays match the point count.
    pub fn validate(&self) -> Result<(), CloudError> {
        if let Some(i) = self.points.iter().position(|p| !p.coords.iter().all(|c| c.is_finite())) {
            return Err(CloudError::NonFinitePoint { index: i });
        }
        if let Some(n) = &self.normals {
            if n.len() != self.points.len() {
                return Err(CloudError::LengthMismatch {
                    what: "normals",
                    len: n.len(),
                    points: self.points.len(),
                });
            }
            if let Some(i) = n.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
                return Err(CloudError::NonFiniteNormal { index: i });
            }
        }
        if let Some(l) = &self.labels {
            if l.len() != self.points.len() {
                return Err(CloudError::LengthMismatch {
                    what: "labels",
                    len: l.len(),
                    points: self.points.len(),
                });
            }
        }
        Ok(())
    }

    /// The subset of points at `indices`, carrying normals and labels along.
    pub fn select(&self, indices: &[usize]) -> PointCloud {
        PointCloud {
            points: indices.iter().map(|&i| self.points[i]).collect(),
            normals: self.normals.as_ref().map(|n| indices.iter().map(|&i| n[i]).collect()),
            labels: self.labels.as_ref().map(|l| indices.iter().map(|&i| l[i]).collect()),
            viewpoint: self.viewpoint,
        }
    }

    /// The points as plain arrays (the layout kd-trees take).
    pub fn as_arrays(&self) -> Vec<[f64; 3]> {
        self.points.iter().map(|p| [p.x, p.y, p.z]).collect()
    }
}
