//! An object model: CAD mesh, symmetry and cached candidates.

use super::RegistrationError;
use crate::candidates::{
    look_at_rotation, render_visible, CandidateParams, CandidateSet, PreparedMesh, VisibleSurface,
};
use crate::cloud::Viewpoint;
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use scenes::{ObjectClass, TriMesh};
use serde::{Deserialize, Serialize};

/// Rotational symmetry of an object, in its own frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Symmetry {
    /// No symmetry: every rotation is distinguishable.
    None,
    /// Continuous symmetry about an axis (a turned part: the cap, the funnel): rotations about it are
    /// indistinguishable and are not counted as error.
    Axial {
        /// Axis direction, object frame.
        axis: Unit<Vector3<f64>>,
        /// A point on the axis, object frame, metres.
        point: Point3<f64>,
    },
}

/// What registration knows about one object: its name, class, mesh, symmetry and candidates rendered once
/// (the cache per object and view, reused by every frame).
#[derive(Debug)]
pub struct ObjectModel {
    /// Object name (reports, errors).
    pub name: String,
    /// Semantic class; its id selects the crop.
    pub class: ObjectClass,
    /// Rotational symmetry, for errors and pruning.
    pub symmetry: Symmetry,
    mesh: PreparedMesh,
    candidates: CandidateSet,
}

impl ObjectModel {
    /// Validates `mesh` (object frame, metres, +z up when the object stands on a table) and renders its
    /// candidates. Bad meshes (no faces, non-finite vertices, bad indices) give an error naming the object.
    pub fn new(
        name: &str,
        class: ObjectClass,
        mesh: &TriMesh,
        symmetry: Symmetry,
        params: &CandidateParams,
    ) -> Result<Self, RegistrationError> {
        let err = |source| RegistrationError::Model { object: name.to_string(), source };
        let mesh = PreparedMesh::new(name, mesh).map_err(err)?;
        let candidates = CandidateSet::build(&mesh, params).map_err(err)?;
        Ok(Self { name: name.to_string(), class, symmetry, mesh, candidates })
    }

    /// The prepared mesh.
    pub fn mesh(&self) -> &PreparedMesh {
        &self.mesh
    }

    /// The cached candidates.
    pub fn candidates(&self) -> &CandidateSet {
        &self.candidates
    }

    /// The model surface visible from `viewpoint` (cloud frame) when the object sits at `t_cloud_object`, in the
    /// object frame: the render camera stands at the viewpoint and looks at the object's centre, with the
    /// candidates' focal length and resolution (focal lowered to fit the object).
    pub fn render_from(&self, t_cloud_object: &Isometry3<f64>, viewpoint: &Viewpoint) -> VisibleSurface {
        let centre = t_cloud_object * self.mesh.centre();
        let forward = centre - viewpoint.origin;
        let dist = forward.norm().max(self.mesh.radius() * 1.05);
        let r_cloud_view = look_at_rotation(&forward, &viewpoint.up);
        let t_cloud_view = Isometry3::from_parts(
            Translation3::from(viewpoint.origin.coords),
            UnitQuaternion::from_rotation_matrix(&r_cloud_view),
        );
        let camera = self.candidates.params.camera_for(self.mesh.radius(), dist);
        render_visible(&self.mesh, &(t_cloud_object.inverse() * t_cloud_view), &camera)
    }
}
