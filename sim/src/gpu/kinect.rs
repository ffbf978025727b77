//! Kinect1 captures with the GPU renderer: the three views (IR, RGB, projector) in one submission, then the
//! same noise model as the CPU path, applied on the CPU after readback
//! ([`Kinect1Sim::capture_from_views`]).

use nalgebra::Isometry3;
use robots::sensor::{Frame, FrameTruth, JointState};

use super::{GpuError, GpuRenderer, ViewRequest};
use crate::kinect::{CaptureViews, Kinect1Sim};
use crate::render::{RenderOptions, RenderScene};

impl GpuRenderer {
    /// [`Kinect1Sim::capture`] with the views rendered on the GPU; `t_world_ir` is the pose of the IR
    /// optical frame in the world.
    pub fn capture(
        &mut self,
        kinect: &Kinect1Sim,
        scene: &RenderScene,
        t_world_ir: &Isometry3<f64>,
        index: u64,
        time_s: f64,
        joints: JointState,
    ) -> Result<(Frame, FrameTruth), GpuError> {
        let (frame, truth, _) = self.capture_with_views(kinect, scene, t_world_ir, index, time_s, joints)?;
        Ok((frame, truth))
    }

    /// [`GpuRenderer::capture`], also returning the renders.
    pub fn capture_with_views(
        &mut self,
        kinect: &Kinect1Sim,
        scene: &RenderScene,
        t_world_ir: &Isometry3<f64>,
        index: u64,
        time_s: f64,
        joints: JointState,
    ) -> Result<(Frame, FrameTruth, CaptureViews), GpuError> {
        let rig = &kinect.rig;
        // The same cameras and options as `Kinect1Sim::capture_with_views`.
        let mut requests = vec![
            ViewRequest {
                camera: rig.ir,
                t_world_camera: *t_world_ir,
                opts: RenderOptions { shading: false, ..Default::default() },
            },
            ViewRequest {
                camera: rig.rgb,
                t_world_camera: t_world_ir * rig.t_ir_rgb,
                opts: RenderOptions { normals: false, ..Default::default() },
            },
        ];
        if !kinect.params.no_noise {
            requests.push(ViewRequest {
                camera: kinect.projector_camera(),
                t_world_camera: t_world_ir * rig.t_ir_projector,
                opts: RenderOptions::depth_only(),
            });
        }
        let mut views = self.render_views(scene, &requests)?.into_iter();
        let (Some(ir), Some(rgb)) = (views.next(), views.next()) else {
            unreachable!("two views requested");
        };
        let projector = views.next();
        Ok(kinect.capture_from_views(
            scene,
            t_world_ir,
            CaptureViews { ir, rgb, projector },
            index,
            time_s,
            joints,
        ))
    }
}
