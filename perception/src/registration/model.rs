//! An object model: CAD mesh, symmetry and cached candidates.

use super::RegistrationError;
use crate::candidates::{
    look_at_rotation, render_visible, CandidateParams, CandidateSet, PreparedMesh, ViewCamera, VisibleSurface,
};
use crate::cloud::Viewpoint;
use crate::icp::ProjectiveView;
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use scenes::{ObjectClass, ObjectKind, TriMesh};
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
    /// `order`-fold symmetry about an axis (a rotation by 2π/order maps the object onto itself), e.g. the oil
    /// bottle's rounded-rectangle body (order 2 about its vertical axis).
    Discrete {
        /// Axis direction, object frame.
        axis: Unit<Vector3<f64>>,
        /// A point on the axis, object frame, metres.
        point: Point3<f64>,
        /// Number of indistinguishable rotations (≥ 2).
        order: u32,
    },
}

impl Symmetry {
    /// Continuous symmetry about the object's z axis through its origin (the cap, the funnel).
    pub fn about_z() -> Self {
        Symmetry::Axial { axis: Vector3::z_axis(), point: Point3::origin() }
    }

    /// `order`-fold symmetry about the object's z axis through its origin.
    pub fn discrete_about_z(order: u32) -> Self {
        Symmetry::Discrete { axis: Vector3::z_axis(), point: Point3::origin(), order }
    }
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
    /// candidates (skipping views that a symmetry about the up axis makes redundant). Bad meshes (no faces, non-finite vertices, bad indices) give an error naming the object.
    pub fn new(
        name: &str,
        class: ObjectClass,
        mesh: &TriMesh,
        symmetry: Symmetry,
        params: &CandidateParams,
    ) -> Result<Self, RegistrationError> {
        let err = |source| RegistrationError::Model { object: name.to_string(), source };
        let mesh = PreparedMesh::new(name, mesh).map_err(err)?;
        // Views that differ by a symmetry rotation about the up axis render the same surface: skip them.
        let mut params = params.clone();
        let about_up = |axis: &Unit<Vector3<f64>>, point: &Point3<f64>| {
            axis.z.abs() > 1.0 - 1e-9 && (point.x - mesh.centre().x).hypot(point.y - mesh.centre().y) < 1e-4
        };
        match symmetry {
            Symmetry::Axial { axis, point } if about_up(&axis, &point) => {
                params.azimuth_range_deg = params.azimuth_range_deg.min(params.azimuth_step_deg);
            }
            Symmetry::Discrete { axis, point, order } if order > 1 && about_up(&axis, &point) => {
                params.azimuth_range_deg = params.azimuth_range_deg.min(360.0 / order as f64);
            }
            _ => {}
        }
        let candidates = CandidateSet::build(&mesh, &params).map_err(err)?;
        Ok(Self { name: name.to_string(), class, symmetry, mesh, candidates })
    }

    /// The model of a scene object kind with its symmetry: the engine has none; the funnel and the cap are
    /// treated as continuous about their z axis (the cap's 30 knurls are 0.8 mm deep, below what a Kinect
    /// resolves); the oil bottle's rounded-rectangle body is 2-fold about z.
    pub fn for_kind(kind: &ObjectKind, params: &CandidateParams) -> Result<Self, RegistrationError> {
        let symmetry = match kind {
            ObjectKind::Funnel | ObjectKind::Cap => Symmetry::about_z(),
            ObjectKind::OilBottle => Symmetry::discrete_about_z(2),
            _ => Symmetry::None,
        };
        Self::new(kind.name(), kind.class(), &kind.mesh(), symmetry, params)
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
    /// object frame, sampled about every `spacing_m` metres on surfaces facing the camera: the render camera
    /// stands at the viewpoint and looks at the object's centre, with a focal length of distance / spacing and
    /// an image just large enough for the object (at most 640 px).
    pub fn render_from(
        &self,
        t_cloud_object: &Isometry3<f64>,
        viewpoint: &Viewpoint,
        spacing_m: f64,
    ) -> VisibleSurface {
        self.render_from_view(t_cloud_object, viewpoint, spacing_m).0
    }

    /// [`ObjectModel::render_from`] with the render camera as a [`ProjectiveView`] in the object frame (for
    /// projective ICP association against the rendered surface, [`crate::icp::IcpTarget::with_view`]).
    pub fn render_from_view(
        &self,
        t_cloud_object: &Isometry3<f64>,
        viewpoint: &Viewpoint,
        spacing_m: f64,
    ) -> (VisibleSurface, ProjectiveView) {
        let centre = t_cloud_object * self.mesh.centre();
        let forward = centre - viewpoint.origin;
        let dist = forward.norm().max(self.mesh.radius() * 1.05);
        let r_cloud_view = look_at_rotation(&forward, &viewpoint.up);
        let t_cloud_view = Isometry3::from_parts(
            Translation3::from(viewpoint.origin.coords),
            UnitQuaternion::from_rotation_matrix(&r_cloud_view),
        );
        let focal_px = dist / spacing_m.max(1e-4);
        let half_angle = (self.mesh.radius() / dist).clamp(0.0, 0.99).asin();
        let size = (2.0 * focal_px * half_angle.tan() + 6.0).ceil().clamp(8.0, 640.0) as u32;
        let fit = (size as f64 * 0.5 - 2.0) / half_angle.tan().max(1e-9);
        let camera = ViewCamera { width: size, height: size, focal_px: focal_px.min(fit) };
        let t_object_view = t_cloud_object.inverse() * t_cloud_view;
        (render_visible(&self.mesh, &t_object_view, &camera), camera.projective(&t_object_view))
    }
}
