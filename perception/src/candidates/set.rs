//! The candidate set of one object: one rendered view per (azimuth, elevation, roll), with ICP targets built once.

use super::raster::{render_visible, PreparedMesh, ViewCamera, VisibleSurface};
use super::view::{look_at_rotation, roll, ViewDirection};
use super::CandidateError;
use crate::cloud::{voxel_downsample, PointCloud};
use crate::icp::IcpTarget;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How candidates are rendered.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CandidateParams {
    /// Azimuth step, degrees; views at 0, step, 2·step, .. < `azimuth_range_deg`.
    pub azimuth_step_deg: f64,
    /// Azimuths covered, degrees: 360 in general; 360/n for an object with n-fold symmetry about its up axis,
    /// and one view per elevation (any value <= the step) for an axially symmetric one.
    pub azimuth_range_deg: f64,
    /// Elevations above the object's horizontal plane, degrees (keep within ±85).
    pub elevations_deg: Vec<f64>,
    /// Rolls about the optical axis, degrees (0 = object up appears up).
    pub rolls_deg: Vec<f64>,
    /// Camera distance from the object's centre, metres (match the sensor's working distance).
    pub distance_m: f64,
    /// Focal length, pixels (match the sensor); lowered when needed so the whole object fits in the image.
    pub focal_px: f64,
    /// Render width and height, pixels (the paper uses 250).
    pub resolution_px: u32,
    /// Optional voxel down-sampling of each candidate (metres); `None` keeps one point per covered pixel.
    pub voxel_m: Option<f64>,
    /// Voxel size of the coarse copy used for the first ICP stage, metres.
    pub coarse_voxel_m: f64,
    /// At most this many points in the coarse copy (an even stride over its voxel centres).
    pub coarse_max_points: usize,
}

impl Default for CandidateParams {
    /// 30° azimuth steps at elevations 25° and 50° (24 views: a head camera sees table objects from 25-55°
    /// above; ICP covers the gaps), 1.0 m, f = 525 px, 250 px, coarse voxel 10 mm, at most 400 coarse points.
    fn default() -> Self {
        Self {
            azimuth_step_deg: 30.0,
            azimuth_range_deg: 360.0,
            elevations_deg: vec![25.0, 50.0],
            rolls_deg: vec![0.0],
            distance_m: 1.0,
            focal_px: 525.0,
            resolution_px: 250,
            voxel_m: None,
            coarse_voxel_m: 0.01,
            coarse_max_points: 400,
        }
    }
}

impl CandidateParams {
    /// The views of the grid, in a fixed order (elevation, then azimuth, then roll).
    pub fn views(&self) -> Vec<ViewDirection> {
        let n_az =
            ((self.azimuth_range_deg.min(360.0) / self.azimuth_step_deg) - 1e-9).ceil().max(1.0) as usize;
        let mut out = Vec::new();
        for &el in &self.elevations_deg {
            for a in 0..n_az {
                for &r in &self.rolls_deg {
                    out.push(ViewDirection {
                        azimuth_rad: (a as f64 * self.azimuth_step_deg).to_radians(),
                        elevation_rad: el.to_radians(),
                        roll_rad: r.to_radians(),
                    });
                }
            }
        }
        out
    }

    fn check(&self) -> Result<(), CandidateError> {
        let bad = |name, value: f64, why| Err(CandidateError::InvalidParameter { name, value, why });
        if !(self.azimuth_step_deg > 0.0 && self.azimuth_step_deg <= 360.0) {
            return bad("azimuth_step_deg", self.azimuth_step_deg, "must be in (0, 360]");
        }
        if let Some(&e) = self.elevations_deg.iter().find(|e| e.abs() > 85.0 || !e.is_finite()) {
            return bad("elevations_deg", e, "must be within ±85");
        }
        if self.elevations_deg.is_empty() || self.rolls_deg.is_empty() {
            return bad("elevations_deg/rolls_deg", 0.0, "need at least one value each");
        }
        let positive = |x: f64| x > 0.0 && x.is_finite();
        if !positive(self.distance_m) || !positive(self.focal_px) || self.resolution_px < 8 {
            return bad(
                "distance_m/focal_px/resolution_px",
                self.distance_m,
                "must be positive (resolution >= 8)",
            );
        }
        if !positive(self.coarse_voxel_m) {
            return bad("coarse_voxel_m", self.coarse_voxel_m, "must be positive");
        }
        Ok(())
    }

    /// The render camera for a mesh of bounding radius `radius_m` seen from `distance_m`: the configured focal
    /// length, lowered so the bounding sphere fits inside the image with a 2-pixel margin.
    pub fn camera_for(&self, radius_m: f64, distance_m: f64) -> ViewCamera {
        let half = (self.resolution_px as f64 * 0.5 - 2.0).max(1.0);
        let s = (radius_m / distance_m).clamp(0.0, 0.99);
        let ang = s.asin();
        let fit = half / ang.tan().max(1e-9);
        ViewCamera { width: self.resolution_px, height: self.resolution_px, focal_px: self.focal_px.min(fit) }
    }
}

/// One candidate: the surface visible from one view, in the object frame, ready for ICP.
#[derive(Debug)]
pub struct Candidate {
    /// Position in the set.
    pub index: usize,
    /// The view it was rendered from.
    pub view: ViewDirection,
    /// Pose of the render camera in the object frame (optical convention).
    pub t_object_view: Isometry3<f64>,
    /// Centroid of the visible points, object frame.
    pub centroid_object: Point3<f64>,
    /// Rotation `R_ray_object`, where the "ray" frame is the render camera turned to look straight at
    /// `centroid_object` (same up). An observed crop whose centroid lies along a viewing ray gets the initial
    /// orientation `R_cloud_ray * R_ray_object`.
    pub r_ray_object: Rotation3<f64>,
    /// Every visible point with its normal (one per covered pixel, or voxel-filtered).
    pub fine: IcpTarget,
    /// Voxel-down-sampled copy for the coarse stage.
    pub coarse: IcpTarget,
}

/// All candidates of one object, built once and reused across frames.
#[derive(Debug)]
pub struct CandidateSet {
    /// The parameters they were built with.
    pub params: CandidateParams,
    /// Candidates in [`CandidateParams::views`] order (views that saw nothing are skipped).
    pub candidates: Vec<Candidate>,
}

impl CandidateSet {
    /// Renders every view of `params` (in parallel) and builds its kd-trees.
    pub fn build(mesh: &PreparedMesh, params: &CandidateParams) -> Result<Self, CandidateError> {
        params.check()?;
        let views = params.views();
        let dist = params.distance_m.max(mesh.radius() * 1.05);
        let camera = params.camera_for(mesh.radius(), dist);
        let built: Vec<Result<Option<Candidate>, CandidateError>> = views
            .par_iter()
            .enumerate()
            .map(|(i, view)| {
                let toward = view.toward_camera();
                let eye = mesh.centre() + toward * dist;
                let r_object_view = look_at_rotation(&-toward, &Vector3::z()) * roll(view.roll_rad);
                let t_object_view = Isometry3::from_parts(
                    Translation3::from(eye.coords),
                    UnitQuaternion::from_rotation_matrix(&r_object_view),
                );
                let surface = render_visible(mesh, &t_object_view, &camera);
                Candidate::from_surface(i, *view, t_object_view, surface, params)
            })
            .collect();
        let mut candidates = Vec::with_capacity(built.len());
        for c in built {
            if let Some(c) = c? {
                candidates.push(c);
            }
        }
        if candidates.is_empty() {
            let v = views[0];
            return Err(CandidateError::EmptyView {
                name: mesh.name.clone(),
                azimuth_deg: v.azimuth_rad.to_degrees(),
                elevation_deg: v.elevation_rad.to_degrees(),
            });
        }
        for (k, c) in candidates.iter_mut().enumerate() {
            c.index = k;
        }
        Ok(Self { params: params.clone(), candidates })
    }

    /// Number of candidates.
    pub fn len(&self) -> usize {
        self.candidates.len()
    }

    /// True when there are none (cannot happen for a built set).
    pub fn is_empty(&self) -> bool {
        self.candidates.is_empty()
    }
}

impl Candidate {
    /// A candidate from a rendered surface; `None` when the surface has fewer than 10 points.
    pub fn from_surface(
        index: usize,
        view: ViewDirection,
        t_object_view: Isometry3<f64>,
        surface: VisibleSurface,
        params: &CandidateParams,
    ) -> Result<Option<Self>, CandidateError> {
        if surface.points.len() < 10 {
            return Ok(None);
        }
        let cloud =
            PointCloud { points: surface.points, normals: Some(surface.normals), ..Default::default() };
        let vox = |c: &PointCloud, m: f64| {
            voxel_downsample(c, m).map_err(|_| CandidateError::InvalidParameter {
                name: "voxel_m",
                value: m,
                why: "must be positive",
            })
        };
        let fine = match params.voxel_m {
            Some(m) => vox(&cloud, m)?,
            None => cloud,
        };
        let mut coarse = vox(&fine, params.coarse_voxel_m)?;
        coarse.normals = coarse.normals.map(|n| crate::registration::stride_cap(n, params.coarse_max_points));
        coarse.points = crate::registration::stride_cap(coarse.points, params.coarse_max_points);
        let centroid_object = fine.centroid().unwrap_or_else(Point3::origin);
        let eye = Point3::from(t_object_view.translation.vector);
        let up_view = t_object_view.rotation * -Vector3::y();
        let r_object_ray = look_at_rotation(&(centroid_object - eye), &up_view);
        let target = |c: PointCloud| {
            IcpTarget::new(c.points, c.normals).map_err(|_| CandidateError::InvalidParameter {
                name: "candidate",
                value: index as f64,
                why: "could not build its kd-tree",
            })
        };
        Ok(Some(Self {
            index,
            view,
            t_object_view,
            centroid_object,
            r_ray_object: r_object_ray.inverse(),
            fine: target(fine)?,
            coarse: target(coarse)?,
        }))
    }
}
