//! The per-frame pipeline: depth conversion and bilateral filter, colour/label registration, pyramids,
//! tracking against the predicted view, fusion, clean-up and the next prediction.

use std::time::Instant;

use image::{GrayImage, RgbImage};
use nalgebra::Isometry3;
use rayon::prelude::*;
use robots::sensor::DepthImage;
use robots::{CameraModel, Kinect1Rig};
use serde::Serialize;

use super::camera::FusionCamera;
use super::error::FusionError;
use super::filter::BilateralFilter;
use super::map::{FuseStats, Measurements, PredictedSurfels, SurfelMap};
use super::params::{FusionParams, InitMode, TrackingMode};
use super::predict::{grey, label_intensity, PredictedIntensity, Prediction};
use super::pyramid::MapPyramid;
use super::register::ColorRegistration;
use super::surfel::NO_LABEL;
use super::tracking::{track_with, TrackScratch, TrackingStats};

/// The cameras the pipeline is fed by.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorSetup {
    /// The depth camera (Kinect: the IR camera); depth images and the tracked pose are in this camera.
    pub depth: CameraModel,
    /// The colour camera and `T_depth_color` (pose of the colour camera in the depth camera), for RGB and
    /// label images taken by a separate camera; `None` when they are already registered to the depth camera
    /// (TUM RGB-D).
    pub color: Option<(CameraModel, Isometry3<f64>)>,
}

impl SensorSetup {
    /// A Kinect1: depth in the IR camera, RGB and labels in the RGB camera at `t_ir_rgb`.
    pub fn kinect(rig: &Kinect1Rig) -> Self {
        Self { depth: rig.ir, color: Some((rig.rgb, rig.t_ir_rgb)) }
    }

    /// One camera for everything (images registered to the depth camera).
    pub fn registered(depth: CameraModel) -> Self {
        Self { depth, color: None }
    }
}

/// One frame handed to [`Fusion::process`].
#[derive(Clone, Copy, Debug)]
pub struct FrameInput<'a> {
    /// Frame number (for reports).
    pub index: u64,
    /// Capture time, seconds.
    pub time_s: f64,
    /// Depth image in the depth camera; 0 and 65535 are invalid.
    pub depth: &'a DepthImage,
    /// Metres per depth unit (Kinect frames: 0.001; TUM: 0.0002).
    pub depth_scale_m: f32,
    /// RGB image in the colour camera (or the depth camera when the setup has no colour camera).
    pub rgb: Option<&'a RgbImage>,
    /// Label image (class ids) in the same camera as `rgb`.
    pub labels: Option<&'a GrayImage>,
    /// A prior of `T_world_camera` (depth camera), e.g. from head kinematics, used per [`InitMode`].
    pub t_world_prior: Option<Isometry3<f64>>,
}

/// Wall-clock time of each stage of one frame, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StageTimes {
    /// Depth to metres and the bilateral filter.
    pub filter_ms: f64,
    /// Labels and colour registered from the colour camera onto the depth pixels.
    pub register_ms: f64,
    /// Vertex, normal and intensity maps and their 3-level pyramid.
    pub pyramid_ms: f64,
    /// Of `pyramid_ms`: the level-0 vertex and normal maps.
    pub vertex_normal_ms: f64,
    /// Tracking: projective data association and the 6x6 Gauss-Newton steps, all levels.
    pub track_ms: f64,
    /// Fusion: association with the predicted index map, averaging, new surfels.
    pub fuse_ms: f64,
    /// Of `fuse_ms`: the update of the matched surfels and the new surfels (the rest is association).
    pub fuse_update_ms: f64,
    /// Clean-up: removal of unstable surfels, merging of duplicates.
    pub cleanup_ms: f64,
    /// Predicted view (surfel splatting and its pyramid) for the next frame.
    pub predict_ms: f64,
    /// Of `predict_ms`: the pyramid of the predicted view (the rest is splatting).
    pub predict_pyramid_ms: f64,
    /// Whole frame.
    pub total_ms: f64,
}

/// What happened to one frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FrameReport {
    /// Frame number given.
    pub index: u64,
    /// Capture time, seconds.
    pub time_s: f64,
    /// Estimated `T_world_camera` (depth camera).
    #[serde(skip)]
    pub t_world_camera: Isometry3<f64>,
    /// Tracking statistics (`None` on the first frame or without tracking).
    pub tracking: Option<TrackingStats>,
    /// Fusion counts.
    pub matched: usize,
    /// Surfels updated.
    pub updated: usize,
    /// Surfels created.
    pub created: usize,
    /// Surfels removed as unstable.
    pub removed: usize,
    /// Surfels in the map after this frame.
    pub surfels: usize,
    /// Valid depth pixels.
    pub valid_pixels: usize,
    /// Stage timings.
    pub times: StageTimes,
}

/// The live frame's buffers: depth, filtered depth, labels and colour on the depth pixels, and the live
/// pyramid; rewritten every frame by [`LiveFrame::prepare`].
#[derive(Debug)]
struct LiveFrame {
    registration: Option<ColorRegistration>,
    filter: BilateralFilter,
    raw_m: Vec<f32>,
    filtered_m: Vec<f32>,
    scratch: Vec<f32>,
    labels: Vec<u8>,
    colors: Vec<[u8; 3]>,
    live: MapPyramid,
}

/// What [`LiveFrame::prepare`] found and how long it took.
#[derive(Clone, Copy, Debug)]
struct Prepared {
    valid: usize,
    has_color: bool,
    intensity: PredictedIntensity,
    filter_ms: f64,
    register_ms: f64,
    pyramid_ms: f64,
    vertex_normal_ms: f64,
}

/// The dense semantic mapper: feed it frames in order with [`Fusion::process`].
#[derive(Debug)]
pub struct Fusion {
    params: FusionParams,
    camera: FusionCamera,
    frame_buffers: LiveFrame,
    status: Vec<u8>,
    prediction: Prediction,
    track_scratch: TrackScratch,
    map: SurfelMap,
    frame: u32,
    pose: Isometry3<f64>,
    initial_pose_set: bool,
    last_prior: Option<Isometry3<f64>>,
    trajectory: Vec<(f64, Isometry3<f64>)>,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl LiveFrame {
    /// Depth to metres and the bilateral filter, labels and colour onto the depth pixels, the live pyramid.
    fn prepare(
        &mut self,
        camera: &FusionCamera,
        input: &FrameInput,
        p: &FusionParams,
    ) -> Result<Prepared, FusionError> {
        let t0 = Instant::now();
        // Depth to metres, range-gated.
        let (min_m, max_m, scale) = (p.min_depth_m, p.max_depth_m, input.depth_scale_m);
        let valid: usize = self
            .raw_m
            .par_iter_mut()
            .zip(input.depth.as_raw().par_iter())
            .map(|(o, &d)| {
                let z = d as f32 * scale;
                if d == 0 || d == u16::MAX || z < min_m || z > max_m {
                    *o = 0.0;
                    0
                } else {
                    *o = z;
                    1
                }
            })
            .sum();
        if valid == 0 {
            return Err(FusionError::NoValidDepth { index: input.index, min_m, max_m });
        }
        let (w, h) = (camera.width(), camera.height());
        self.filter.apply(&self.raw_m, w, h, &mut self.scratch, &mut self.filtered_m);
        let filter_ms = ms(t0);

        let t_reg = Instant::now();
        // Labels and colour onto the depth pixels.
        let has_color = input.rgb.is_some();
        match &mut self.registration {
            Some(reg) => {
                if input.rgb.is_some() || input.labels.is_some() {
                    reg.map_pixels(camera, &self.raw_m);
                }
                match input.labels {
                    Some(l) => reg.sample_labels(l.as_raw(), &mut self.labels),
                    None => self.labels.fill(NO_LABEL),
                }
                if let Some(rgb) = input.rgb {
                    reg.sample_colors(rgb.as_raw(), &mut self.colors);
                }
            }
            None => {
                match input.labels {
                    Some(l) => self.labels.copy_from_slice(l.as_raw()),
                    None => self.labels.fill(NO_LABEL),
                }
                if let Some(rgb) = input.rgb {
                    self.colors
                        .par_iter_mut()
                        .zip(rgb.as_raw().par_chunks(3))
                        .for_each(|(o, c)| *o = [c[0], c[1], c[2]]);
                }
            }
        }

        let register_ms = ms(t_reg);

        // Live pyramid.
        let t_pyr = Instant::now();
        // Normals from the filtered depth; positions from the raw depth, which the map is built from too
        // (a bilateral filter with σ_r = 30 mm bends depth steps of a few centimetres, which biases ICP
        // against a map of raw positions).
        if p.track_raw_vertices {
            self.live.compute_level0_normals_from_depth(camera, &self.filtered_m);
            self.live.set_depth(camera, &self.raw_m);
        } else {
            self.live.set_depth(camera, &self.filtered_m);
            self.live.compute_level0_normals();
        }
        let vertex_normal_ms = ms(t_pyr);
        let intensity = match p.mode {
            TrackingMode::IcpLabel if input.labels.is_some() => {
                PredictedIntensity::Label(p.label_intensity_scale)
            }
            TrackingMode::IcpRgb if has_color => PredictedIntensity::Grey,
            _ => PredictedIntensity::None,
        };
        {
            let (labels, colors, raw) = (&self.labels, &self.colors, &self.raw_m);
            let mapped = |i: usize| raw[i] > 0.0;
            self.live.levels[0].intensity.par_iter_mut().enumerate().for_each(|(i, a)| {
                *a = match intensity {
                    PredictedIntensity::None => f32::NAN,
                    PredictedIntensity::Label(s) => label_intensity(labels[i], s),
                    PredictedIntensity::Grey => {
                        if mapped(i) && colors[i] != [0, 0, 0] {
                            grey(colors[i])
                        } else {
                            f32::NAN
                        }
                    }
                };
            });
        }
        self.live.build_from_level0(intensity != PredictedIntensity::None, false);
        let pyramid_ms = ms(t_pyr);
        Ok(Prepared { valid, has_color, intensity, filter_ms, register_ms, pyramid_ms, vertex_normal_ms })
    }
}

impl Fusion {
    /// A pipeline for `setup` with `params`; the first frame is placed at the identity (see
    /// [`Fusion::set_initial_pose`]).
    ///
    /// # Errors
    /// [`FusionError::BadParameter`] for invalid parameters or an empty camera.
    pub fn new(setup: &SensorSetup, params: FusionParams) -> Result<Self, FusionError> {
        params.validate()?;
        let (w, h) = (setup.depth.width() as usize, setup.depth.height() as usize);
        if w < 8 || h < 8 {
            return Err(FusionError::BadParameter {
                name: "depth camera size",
                value: format!("{w}x{h}"),
                why: "at least 8x8 pixels (3 pyramid levels)",
            });
        }
        let camera = FusionCamera::new(&setup.depth);
        let n = w * h;
        let registration = setup.color.as_ref().map(|(c, t)| ColorRegistration::new(c, t, n));
        let filter = BilateralFilter::new(
            params.bilateral_radius,
            params.bilateral_sigma_px,
            params.bilateral_sigma_m,
            params.bilateral_exact,
        );
        Ok(Self {
            frame_buffers: LiveFrame {
                registration,
                filter,
                raw_m: vec![0.0; n],
                filtered_m: vec![0.0; n],
                scratch: vec![0.0; n],
                labels: vec![NO_LABEL; n],
                colors: vec![[0; 3]; n],
                live: MapPyramid::new(&camera),
            },
            prediction: Prediction::new(&camera),
            track_scratch: TrackScratch::default(),
            params,
            status: vec![0; n],
            map: SurfelMap::new(),
            frame: 0,
            pose: Isometry3::identity(),
            initial_pose_set: false,
            last_prior: None,
            trajectory: Vec::new(),
            camera,
        })
    }

    /// Sets the pose of the first frame (`T_world_camera`); ignored after it. Without it the first frame is
    /// placed at its prior (prior init modes) or at the identity.
    pub fn set_initial_pose(&mut self, t_world_camera: Isometry3<f64>) {
        if self.frame == 0 {
            self.pose = t_world_camera;
            self.initial_pose_set = true;
        }
    }

    /// The parameters.
    pub fn params(&self) -> &FusionParams {
        &self.params
    }

    /// The depth camera as fusion uses it.
    pub fn camera(&self) -> &FusionCamera {
        &self.camera
    }

    /// The map.
    pub fn map(&self) -> &SurfelMap {
        &self.map
    }

    /// Adds surfels to the map as they are (world frame), for benchmarks that need a map of a given size
    /// and for seeding a map from elsewhere.
    pub fn extend_map(&mut self, surfels: &[super::surfel::Surfel]) {
        self.map.extend_from_slice(surfels);
    }

    /// The latest `T_world_camera`.
    pub fn pose(&self) -> Isometry3<f64> {
        self.pose
    }

    /// Every processed frame's (time, `T_world_camera`).
    pub fn trajectory(&self) -> &[(f64, Isometry3<f64>)] {
        &self.trajectory
    }

    /// Number of frames processed.
    pub fn frames(&self) -> u32 {
        self.frame
    }

    fn check_size(what: &'static str, got: (u32, u32), want: (u32, u32)) -> Result<(), FusionError> {
        if got != want {
            return Err(FusionError::SizeMismatch {
                what,
                got_w: got.0,
                got_h: got.1,
                want_w: want.0,
                want_h: want.1,
            });
        }
        Ok(())
    }

    /// Tracks and fuses one frame.
    ///
    /// # Errors
    /// [`FusionError::EmptyFrame`], [`FusionError::SizeMismatch`] (depth vs the depth camera, RGB/labels vs
    /// the colour camera), [`FusionError::NoValidDepth`]. The map and pose are unchanged on error.
    pub fn process(&mut self, input: &FrameInput) -> Result<FrameReport, FusionError> {
        let t0 = Instant::now();
        let p = self.params.clone();
        if input.depth.width() == 0 || input.depth.height() == 0 {
            return Err(FusionError::EmptyFrame);
        }
        let want_depth = (self.camera.width() as u32, self.camera.height() as u32);
        Self::check_size("depth", input.depth.dimensions(), want_depth)?;
        let want_color = match &self.frame_buffers.registration {
            Some(r) => (r.color_camera().width() as u32, r.color_camera().height() as u32),
            None => want_depth,
        };
        if let Some(rgb) = input.rgb {
            Self::check_size("rgb", rgb.dimensions(), want_color)?;
        }
        if let Some(l) = input.labels {
            Self::check_size("label", l.dimensions(), want_color)?;
        }
        if !(input.depth_scale_m > 0.0 && input.depth_scale_m.is_finite()) {
            return Err(FusionError::BadParameter {
                name: "depth_scale_m",
                value: input.depth_scale_m.to_string(),
                why: "finite and > 0",
            });
        }

        let Prepared { valid, has_color, intensity, filter_ms, register_ms, pyramid_ms, vertex_normal_ms } =
            self.frame_buffers.prepare(&self.camera, input, &p)?;
        let live = &self.frame_buffers;

        // Tracking.
        let t1 = Instant::now();
        let prior_guess = |prev: &Isometry3<f64>| -> Isometry3<f64> {
            match (p.init, input.t_world_prior, self.last_prior) {
                (InitMode::PriorAbsolute, Some(now), _) => now,
                (InitMode::PriorMotion, Some(now), Some(last)) => prev * (last.inverse() * now),
                _ => *prev,
            }
        };
        let mut tracking = None;
        let pose = if self.frame == 0 {
            match (p.init, input.t_world_prior) {
                (InitMode::PriorAbsolute | InitMode::PriorMotion, Some(now)) if !self.initial_pose_set => now,
                _ => self.pose,
            }
        } else {
            let guess = prior_guess(&self.pose);
            if p.mode == TrackingMode::None || !self.prediction.valid {
                guess
            } else {
                let t_pred = self.prediction.t_world_camera;
                let model_intensity = intensity != PredictedIntensity::None;
                let mut params = p.clone();
                if !model_intensity {
                    params.mode = TrackingMode::Icp;
                }
                let (t_pred_cur, stats) = track_with(
                    &mut self.track_scratch,
                    &self.camera,
                    &live.live,
                    &self.prediction.maps,
                    &params,
                    t_pred.inverse() * guess,
                );
                tracking = Some(stats);
                t_pred * t_pred_cur
            }
        };
        let mut pose = pose;
        pose.rotation.renormalize();
        let track_ms = ms(t1);

        // Fusion.
        let t2 = Instant::now();
        let measurements = Measurements {
            depth_m: &live.raw_m,
            normal: &live.live.levels[0].normal,
            labels: &live.labels,
            colors: &live.colors,
            has_color,
        };
        let pred = PredictedSurfels {
            index: &self.prediction.index,
            vertex: &self.prediction.maps.levels[0].vertex,
            normal: &self.prediction.maps.levels[0].normal,
            radius: &self.prediction.radius,
        };
        let t_pred = self.prediction.t_world_camera;
        let mut stats: FuseStats = self.map.fuse(
            &self.camera,
            &measurements,
            self.prediction.valid.then_some(&pred),
            &t_pred,
            &pose,
            self.frame,
            &p,
            &mut self.status,
        );
        let fuse_ms = ms(t2);
        let t_clean = Instant::now();
        stats.removed =
            self.map.remove_unstable(self.frame, p.confidence_threshold, p.unstable_window_frames);
        let cleanup_ms = ms(t_clean);

        // Prediction for the next frame. (Rendering it at the start of the next frame beside that frame's
        // preprocessing, which shares no data with it, measured no faster: both are parallel already.)
        let t3 = Instant::now();
        self.prediction.render(&self.camera, self.map.surfels(), &pose, p.min_depth_m, intensity);
        let predict_ms = ms(t3);

        self.pose = pose;
        self.last_prior = input.t_world_prior;
        self.frame += 1;
        self.trajectory.push((input.time_s, pose));
        Ok(FrameReport {
            index: input.index,
            time_s: input.time_s,
            t_world_camera: pose,
            tracking,
            matched: stats.matched,
            updated: stats.updated,
            created: stats.created,
            removed: stats.removed,
            surfels: self.map.len(),
            valid_pixels: valid,
            times: StageTimes {
                filter_ms,
                register_ms,
                pyramid_ms,
                vertex_normal_ms,
                track_ms,
                fuse_ms,
                fuse_update_ms: self.map.last_update_ms(),
                cleanup_ms,
                predict_ms,
                predict_pyramid_ms: self.prediction.pyramid_ms,
                total_ms: ms(t0),
            },
        })
    }
}
