//! Depth image to points, registered into the RGB camera frame so that RGB-frame labels index the right points.

use super::{CloudError, FieldOfView, PointCloud, ViewCameraPose, Viewpoint};
use image::{GrayImage, ImageBuffer, Luma};
use nalgebra::{Isometry3, Point2, Point3, Vector2};
use robots::CameraModel;
use serde::{Deserialize, Serialize};

/// What to do with NaN or infinite values in a float depth image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum NanPolicy {
    /// Fail with [`CloudError::NonFiniteDepth`] naming the pixel (default: a NaN usually means a broken
    /// upstream conversion, and silently dropping it hides that).
    #[default]
    Reject,
    /// Treat the pixel as invalid (ROS `32FC1` convention), like a 0.
    Invalid,
}

/// Parameters of depth unprojection.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DepthParams {
    /// Depths below this (metres, along the IR optical axis) are dropped. Default 0.3 m.
    pub min_depth_m: f64,
    /// Depths above this are dropped. Default 4.0 m (past the Kinect1's useful range).
    pub max_depth_m: f64,
    /// A point whose RGB-frame depth is more than this behind the nearest point landing on the same RGB pixel is
    /// hidden from the RGB camera; its label is unknown and set to 0 (background). Metres; default 0.02.
    pub occlusion_tolerance_m: f64,
    /// NaN handling for float depth images.
    pub nan_policy: NanPolicy,
}

impl Default for DepthParams {
    fn default() -> Self {
        Self {
            min_depth_m: 0.3,
            max_depth_m: 4.0,
            occlusion_tolerance_m: 0.02,
            nan_policy: NanPolicy::Reject,
        }
    }
}

/// Turns depth images of the IR (depth) camera into clouds in the RGB camera frame.
///
/// Built once per calibration: it caches the undistorted normalised coordinates of every IR pixel, so a frame
/// costs one multiply-add per pixel instead of an iterative undistortion.
#[derive(Clone, Debug)]
pub struct DepthProjector {
    ir: CameraModel,
    rgb: CameraModel,
    t_rgb_ir: Isometry3<f64>,
    /// Undistorted (x/z, y/z) for each IR pixel, row-major.
    rays: Vec<Vector2<f64>>,
}

impl DepthProjector {
    /// A projector for an IR camera, an RGB camera, and the pose of the IR camera in the RGB camera frame
    /// (`p_rgb = t_rgb_ir * p_ir`). With a `Kinect1Rig` whose `t_ir_rgb` is the RGB pose in the IR frame, pass
    /// `t_ir_rgb.inverse()`.
    pub fn new(ir: CameraModel, rgb: CameraModel, t_rgb_ir: Isometry3<f64>) -> Self {
        let (w, h) = (ir.width(), ir.height());
        let mut rays = Vec::with_capacity((w * h) as usize);
        for v in 0..h {
            for u in 0..w {
                rays.push(ir.pixel_to_normalized(Point2::new(u as f64, v as f64)));
            }
        }
        Self { ir, rgb, t_rgb_ir, rays }
    }

    /// A projector for a Kinect1 rig (its IR and RGB cameras and the RGB camera's pose in the IR frame). Pass
    /// the calibrated rig; in simulation the frame's true rig is an oracle calibration.
    pub fn from_rig(rig: &robots::Kinect1Rig) -> Self {
        Self::new(rig.ir, rig.rgb, rig.t_rgb_ir())
    }

    /// Unprojects `depth_mm` with `labels` and keeps the points of label `id` (e.g. `ObjectClass::id`): the
    /// object's crop, in the RGB camera frame.
    pub fn crop_from_depth_mm(
        &self,
        depth_mm: &ImageBuffer<Luma<u16>, Vec<u16>>,
        labels: &GrayImage,
        id: u8,
        params: &DepthParams,
    ) -> Result<PointCloud, CloudError> {
        Ok(super::crop_label(&self.points_from_depth_mm(depth_mm, Some(labels), params)?, id))
    }

    /// The IR (depth) camera.
    pub fn ir(&self) -> &CameraModel {
        &self.ir
    }

    /// The RGB camera whose frame the clouds are expressed in.
    pub fn rgb(&self) -> &CameraModel {
        &self.rgb
    }

    /// Pose of the IR camera in the RGB camera frame.
    pub fn t_rgb_ir(&self) -> &Isometry3<f64> {
        &self.t_rgb_ir
    }

    /// Unprojects a depth image in millimetres (0 = invalid, the Kinect convention) into the RGB camera frame.
    /// With `labels` (an RGB-frame label image), each point carries the label of the RGB pixel it projects to;
    /// points outside the RGB image are then dropped, and points the RGB camera cannot see get label 0.
    pub fn points_from_depth_mm(
        &self,
        depth_mm: &ImageBuffer<Luma<u16>, Vec<u16>>,
        labels: Option<&GrayImage>,
        params: &DepthParams,
    ) -> Result<PointCloud, CloudError> {
        self.check_sizes(depth_mm.width(), depth_mm.height(), labels)?;
        let w = depth_mm.width();
        let raw = depth_mm.as_raw();
        self.build(w, labels, params, |i| {
            let d = raw[i];
            Ok(if d == 0 { None } else { Some(d as f64 * 1e-3) })
        })
    }

    /// As [`DepthProjector::points_from_depth_mm`] for a float depth image in metres (0 = invalid; NaN handled per
    /// [`DepthParams::nan_policy`]; negative values are an error).
    pub fn points_from_depth_m(
        &self,
        depth_m: &ImageBuffer<Luma<f32>, Vec<f32>>,
        labels: Option<&GrayImage>,
        params: &DepthParams,
    ) -> Result<PointCloud, CloudError> {
        self.check_sizes(depth_m.width(), depth_m.height(), labels)?;
        let w = depth_m.width();
        let raw = depth_m.as_raw();
        self.build(w, labels, params, |i| {
            let d = raw[i];
            let (u, v) = ((i as u32) % w, (i as u32) / w);
            if !d.is_finite() {
                return match params.nan_policy {
                    NanPolicy::Reject => Err(CloudError::NonFiniteDepth { u, v, value: d }),
                    NanPolicy::Invalid => Ok(None),
                };
            }
            if d < 0.0 {
                return Err(CloudError::NegativeDepth { u, v, value: d });
            }
            Ok(if d == 0.0 { None } else { Some(d as f64) })
        })
    }

    fn check_sizes(&self, w: u32, h: u32, labels: Option<&GrayImage>) -> Result<(), CloudError> {
        if w != self.ir.width() || h != self.ir.height() {
            return Err(CloudError::DepthSize {
                got_w: w,
                got_h: h,
                want_w: self.ir.width(),
                want_h: self.ir.height(),
            });
        }
        if let Some(l) = labels {
            if l.width() != self.rgb.width() || l.height() != self.rgb.height() {
                return Err(CloudError::LabelSize {
                    got_w: l.width(),
                    got_h: l.height(),
                    want_w: self.rgb.width(),
                    want_h: self.rgb.height(),
                });
            }
        }
        Ok(())
    }

    fn build(
        &self,
        w: u32,
        labels: Option<&GrayImage>,
        params: &DepthParams,
        depth_at: impl Fn(usize) -> Result<Option<f64>, CloudError>,
    ) -> Result<PointCloud, CloudError> {
        if !(params.min_depth_m >= 0.0 && params.max_depth_m > params.min_depth_m) {
            return Err(CloudError::InvalidParameter {
                name: "max_depth_m",
                value: params.max_depth_m,
                why: "must exceed min_depth_m >= 0",
            });
        }
        let mut points = Vec::with_capacity(self.rays.len() / 2);
        let Some(labels) = labels else {
            for (i, ray) in self.rays.iter().enumerate() {
                if let Some(z) = depth_at(i)? {
                    if z >= params.min_depth_m && z <= params.max_depth_m {
                        points.push(self.t_rgb_ir * Point3::new(ray.x * z, ray.y * z, z));
                    }
                }
            }
            let viewpoint = self.viewpoint(params, false);
            return Ok(PointCloud { points, viewpoint, ..Default::default() });
        };
        let _ = w;
        // Pass 1: points in the RGB frame and the RGB pixel each lands on; a z-buffer per RGB pixel.
        let (rw, rh) = (self.rgb.width() as usize, self.rgb.height() as usize);
        let mut pixel = Vec::with_capacity(self.rays.len() / 2);
        let mut zbuf = vec![f64::INFINITY; rw * rh];
        for (i, ray) in self.rays.iter().enumerate() {
            let Some(z) = depth_at(i)? else { continue };
            if z < params.min_depth_m || z > params.max_depth_m {
                continue;
            }
            let p = self.t_rgb_ir * Point3::new(ray.x * z, ray.y * z, z);
            let Some(px) = self.rgb.project(&p) else { continue };
            let (u, v) = (px.x.round(), px.y.round());
            if u < 0.0 || v < 0.0 || u >= rw as f64 || v >= rh as f64 {
                continue;
            }
            let k = v as usize * rw + u as usize;
            zbuf[k] = zbuf[k].min(p.z);
            points.push(p);
            pixel.push(k as u32);
        }
        // Pass 2: labels, unknown (0) where the RGB camera sees something nearer.
        let raw = labels.as_raw();
        let tol = params.occlusion_tolerance_m;
        let point_labels = points
            .iter()
            .zip(&pixel)
            .map(|(p, &k)| if p.z <= zbuf[k as usize] + tol { raw[k as usize] } else { 0 })
            .collect();
        Ok(PointCloud {
            points,
            normals: None,
            labels: Some(point_labels),
            viewpoint: self.viewpoint(params, true),
        })
    }

    /// The RGB optical frame's viewpoint with the field of view of these cameras: the IR camera and its
    /// range, and with `labelled` the RGB camera too (a labelled point had to land in its image).
    fn viewpoint(&self, params: &DepthParams, labelled: bool) -> Viewpoint {
        let field_of_view = FieldOfView {
            depth: ViewCameraPose { camera: self.ir, t_camera_cloud: self.t_rgb_ir.inverse() },
            depth_range_m: (params.min_depth_m, params.max_depth_m),
            colour: labelled
                .then_some(ViewCameraPose { camera: self.rgb, t_camera_cloud: Isometry3::identity() }),
        };
        Viewpoint { field_of_view: Some(field_of_view), ..Viewpoint::optical_camera() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robots::{Distortion, Intrinsics};

    fn cams() -> (CameraModel, CameraModel) {
        let ir = CameraModel {
            intrinsics: Intrinsics { width: 64, height: 48, fx: 58.0, fy: 58.0, cx: 31.5, cy: 23.5 },
            distortion: Distortion { k1: -0.1, k2: 0.05, p1: 0.001, p2: -0.001, k3: 0.0 },
        };
        let rgb = CameraModel::pinhole(Intrinsics {
            width: 64,
            height: 48,
            fx: 52.0,
            fy: 52.0,
            cx: 31.5,
            cy: 23.5,
        });
        (ir, rgb)
    }

    #[test]
    fn a_flat_wall_unprojects_to_its_depth_and_registers_into_the_rgb_frame() {
        let (ir, rgb) = cams();
        // RGB camera 2.5 cm to the -x of the IR camera: p_rgb = p_ir + (0.025, 0, 0).
        let t_rgb_ir = Isometry3::translation(0.025, 0.0, 0.0);
        let proj = DepthProjector::new(ir, rgb, t_rgb_ir);
        let depth = ImageBuffer::from_pixel(64, 48, Luma([1500u16]));
        let cloud = proj.points_from_depth_mm(&depth, None, &DepthParams::default()).unwrap();
        assert_eq!(cloud.len(), 64 * 48);
        assert!(cloud.points.iter().all(|p| (p.z - 1.5).abs() < 1e-12));
        // Pixel (0, 0) of the IR camera lands where the distorted model says, shifted by the extrinsic.
        let p0 = ir.unproject(Point2::new(0.0, 0.0), 1.5);
        assert!((cloud.points[0] - (p0 + nalgebra::Vector3::new(0.025, 0.0, 0.0))).norm() < 1e-9);
    }

    #[test]
    fn labels_come_from_the_rgb_pixel_each_point_projects_to() {
        let (ir, rgb) = cams();
        let proj = DepthProjector::new(ir, rgb, Isometry3::translation(0.025, 0.0, 0.0));
        let depth = ImageBuffer::from_pixel(64, 48, Luma([1000u16]));
        // Label 3 on the right half of the RGB image.
        let labels = GrayImage::from_fn(64, 48, |u, _| Luma([if u >= 32 { 3 } else { 0 }]));
        let cloud = proj.points_from_depth_mm(&depth, Some(&labels), &DepthParams::default()).unwrap();
        let l = cloud.labels.as_ref().unwrap();
        for (p, &id) in cloud.points.iter().zip(l) {
            let px = rgb.project(p).unwrap();
            assert_eq!(id, if px.x.round() >= 32.0 { 3 } else { 0 });
        }
        assert!(l.iter().filter(|&&x| x == 3).count() > 500);
    }

    #[test]
    fn invalid_pixels_are_dropped_and_nan_or_wrong_sizes_are_errors() {
        let (ir, rgb) = cams();
        let proj = DepthProjector::new(ir, rgb, Isometry3::identity());
        let mut depth = ImageBuffer::from_pixel(64, 48, Luma([800u16]));
        depth.put_pixel(3, 4, Luma([0]));
        let c = proj.points_from_depth_mm(&depth, None, &DepthParams::default()).unwrap();
        assert_eq!(c.len(), 64 * 48 - 1);
        let mut fd = ImageBuffer::from_pixel(64, 48, Luma([0.8f32]));
        fd.put_pixel(5, 6, Luma([f32::NAN]));
        let e = proj.points_from_depth_m(&fd, None, &DepthParams::default()).unwrap_err();
        assert!(matches!(e, CloudError::NonFiniteDepth { u: 5, v: 6, .. }), "{e}");
        let lenient = DepthParams { nan_policy: NanPolicy::Invalid, ..Default::default() };
        assert_eq!(proj.points_from_depth_m(&fd, None, &lenient).unwrap().len(), 64 * 48 - 1);
        let small = ImageBuffer::from_pixel(32, 24, Luma([800u16]));
        assert!(matches!(
            proj.points_from_depth_mm(&small, None, &DepthParams::default()),
            Err(CloudError::DepthSize { .. })
        ));
    }
}
