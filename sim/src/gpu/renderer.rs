//! `GpuRenderer`: the CPU renderer's views ([`ViewBuffers`]) rasterised with wgpu.
//!
//! Per view: a visibility pass rasterises every triangle (vertices through the lens distortion) into a triangle-index
//! texture (hardware depth test), then a compute pass intersects each output pixel's exact ray (the
//! camera model's undistorted pixel centre, the same ray the CPU renderer samples) with the triangles found
//! in the 3x3 texels around it and keeps the nearest hit: triangle index, camera-frame normal and depth.
//! All views of one call go in one submission with one readback. Labels, instance ids and shading (Lambert
//! with the scene's lights, item textures) are filled in on the CPU from the triangle index, with the same
//! formulas as the CPU renderer.

use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;
use robots::CameraModel;
use scenes::TriMesh;

use super::device::{open, Device};
use super::geometry::Geometry;
use super::GpuError;
use crate::render::{LayoutCache, RenderItem, RenderOptions, RenderScene, ViewBuffers, NO_ITEM};

/// Triangle index of "nothing" in the device buffers.
const NONE: u32 = u32::MAX;

/// Triangles up to this long (pixels) are taken from the visibility texel at the pixel when the exact test
/// finds nothing in front of them: their edges bend by far less than a pixel under the lens distortion.
const SMALL_TRIANGLE_PX: f64 = 8.0;

/// Most output pixels per submission (bounds the output and staging buffers: 20 bytes a pixel).
const MAX_PIXELS_PER_SUBMIT: usize = 4 << 20;

/// Tuning of the GPU renderer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuOptions {
    /// Visibility texels per ideal pixel along each axis (1 = one texel per pixel; higher finds thinner
    /// slivers at the cost of fill rate).
    pub supersample: u32,
}

impl Default for GpuOptions {
    fn default() -> Self {
        Self { supersample: 1 }
    }
}

/// One view to render: camera model, pose of its optical frame in the world, and what to compute.
#[derive(Clone, Copy, Debug)]
pub struct ViewRequest {
    /// The camera (intrinsics and distortion).
    pub camera: CameraModel,
    /// `T_world_camera`: pose of the optical camera frame in the world.
    pub t_world_camera: Isometry3<f64>,
    /// Near/far and which outputs.
    pub opts: RenderOptions,
}

/// Per-camera data on the device: the pixel rays.
struct CameraRays {
    camera: CameraModel,
    /// Undistorted normalised coordinates of each pixel centre, f32 pairs.
    rays: wgpu::Buffer,
    /// Largest squared normalised radius of a pixel centre, with a margin: where the visibility pass
    /// stops evaluating the distortion polynomial.
    r2max: f64,
    /// Ideal pinhole pixel coordinates of the samples' bounding box `[u_min, v_min, u_max, v_max]`.
    bounds: [f64; 4],
}

/// Grow-only device buffers reused across calls.
#[derive(Default)]
struct Scratch {
    transforms: Option<wgpu::Buffer>,
    uniforms: Option<wgpu::Buffer>,
    out_tri: Option<wgpu::Buffer>,
    out_nd: Option<wgpu::Buffer>,
    staging: Option<wgpu::Buffer>,
    /// Visibility target and its depth buffer, with their size.
    vis: Option<(wgpu::Texture, wgpu::Texture, wgpu::Texture, u32, u32)>,
}

fn ensure_buffer(
    slot: &mut Option<wgpu::Buffer>,
    device: &wgpu::Device,
    label: &str,
    size: u64,
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    let size = size.max(16).next_multiple_of(16);
    if let Some(b) = slot {
        if b.size() >= size {
            return b.clone();
        }
    }
    // Grow by half again, so a slowly growing workload does not reallocate every call.
    let size = (size + size / 2).next_multiple_of(256);
    let b = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage,
        mapped_at_creation: false,
    });
    *slot = Some(b.clone());
    b
}

/// The wgpu renderer. Holds the device, the pipelines and caches of uploaded geometry and camera rays.
pub struct GpuRenderer {
    dev: Device,
    options: GpuOptions,
    vis_pipeline: wgpu::RenderPipeline,
    resolve_pipeline: wgpu::ComputePipeline,
    vis_layout: wgpu::BindGroupLayout,
    resolve_layout: wgpu::BindGroupLayout,
    geometry: Option<Geometry>,
    cameras: Vec<CameraRays>,
    scratch: Scratch,
}

fn storage_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    read_only: bool,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn uniform_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// Uniforms of the visibility pass (layout of `View` in visibility.wgsl).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct VisUniform {
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    ndc_sx: f32,
    ndc_tx: f32,
    ndc_sy: f32,
    ndc_ty: f32,
    k1: f32,
    k2: f32,
    p1: f32,
    p2: f32,
    k3: f32,
    r2max: f32,
    near_m: f32,
    far_m: f32,
    transform_base: u32,
    pad: [u32; 3],
}

/// Uniforms of the resolve pass (layout of `Resolve` in resolve.wgsl).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ResolveUniform {
    width: u32,
    height: u32,
    vis_w: u32,
    vis_h: u32,
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    ou: f32,
    ov: f32,
    scale: f32,
    near_m: f32,
    far_m: f32,
    transform_base: u32,
    out_base: u32,
    small_px: f32,
    ou_ideal: f32,
    ov_ideal: f32,
    use_ideal: u32,
    pad0: u32,
}

/// Where one view's visibility texels sit on the output pixel grid.
#[derive(Clone, Copy, Debug)]
struct VisFrame {
    /// Output pixel coordinates of texel (0, 0)'s centre.
    ou: f64,
    ov: f64,
    /// Texels needed.
    w: u32,
    h: u32,
}

impl GpuRenderer {
    /// Opens the default GPU adapter with default options. Fails with one line naming what is missing
    /// (no adapter, or an adapter without compute shaders / vertex-stage storage buffers).
    pub fn new() -> Result<Self, GpuError> {
        Self::with_options(GpuOptions::default())
    }

    /// [`GpuRenderer::new`] with explicit options.
    pub fn with_options(options: GpuOptions) -> Result<Self, GpuError> {
        let dev = open()?;
        let device = &dev.device;
        let vs = wgpu::ShaderStages::VERTEX;
        let cs = wgpu::ShaderStages::COMPUTE;
        let vis_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("visibility"),
            entries: &[
                storage_entry(0, vs, true),
                storage_entry(1, vs, true),
                storage_entry(2, vs, true),
                storage_entry(3, vs, true),
                uniform_entry(4, vs),
            ],
        });
        let resolve_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("resolve"),
            entries: &[
                storage_entry(0, cs, true),
                storage_entry(1, cs, true),
                storage_entry(2, cs, true),
                storage_entry(3, cs, true),
                uniform_entry(4, cs),
                wgpu::BindGroupLayoutEntry {
                    binding: 5,
                    visibility: cs,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Uint,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                storage_entry(6, cs, true),
                storage_entry(7, cs, false),
                storage_entry(8, cs, false),
                wgpu::BindGroupLayoutEntry {
                    binding: 9,
                    visibility: cs,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Uint,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
            ],
        });
        let vis_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("visibility.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("visibility.wgsl").into()),
        });
        let resolve_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("resolve.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("resolve.wgsl").into()),
        });
        let vis_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("visibility"),
            bind_group_layouts: &[Some(&vis_layout)],
            immediate_size: 0,
        });
        let resolve_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("resolve"),
            bind_group_layouts: &[Some(&resolve_layout)],
            immediate_size: 0,
        });
        let vis_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("visibility"),
            layout: Some(&vis_pl),
            vertex: wgpu::VertexState {
                module: &vis_module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            // Both faces: open meshes render from both sides, and back faces of closed meshes lie behind
            // their front faces anyway.
            primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &vis_module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: wgpu::TextureFormat::R32Uint,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let resolve_pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("resolve"),
            layout: Some(&resolve_pl),
            module: &resolve_module,
            entry_point: Some("cs_main"),
            compilation_options: Default::default(),
            cache: None,
        });
        Ok(Self {
            dev,
            options,
            vis_pipeline,
            resolve_pipeline,
            vis_layout,
            resolve_layout,
            geometry: None,
            cameras: Vec::new(),
            scratch: Scratch::default(),
        })
    }

    /// One line naming the adapter, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)`.
    pub fn adapter_summary(&self) -> String {
        let i = &self.dev.info;
        format!("{} ({:?}, {:?})", i.name, i.backend, i.device_type)
    }

    /// True when the adapter is a software rasteriser (lavapipe, llvmpipe, WARP).
    pub fn is_software(&self) -> bool {
        self.dev.info.device_type == wgpu::DeviceType::Cpu
    }

    /// Renders one view of `scene` from a camera at `t_world_camera` (pose of the optical frame in the
    /// world): the same outputs as [`crate::render::render_view`].
    pub fn render_view(
        &mut self,
        scene: &RenderScene,
        camera: &CameraModel,
        t_world_camera: &Isometry3<f64>,
        opts: &RenderOptions,
    ) -> Result<ViewBuffers, GpuError> {
        let mut v = self.render_views(
            scene,
            &[ViewRequest { camera: *camera, t_world_camera: *t_world_camera, opts: *opts }],
        )?;
        Ok(v.remove(0))
    }

    /// Renders several views of one scene (one submission and readback per batch of up to about 4 M
    /// pixels).
    pub fn render_views(
        &mut self,
        scene: &RenderScene,
        requests: &[ViewRequest],
    ) -> Result<Vec<ViewBuffers>, GpuError> {
        if !self.geometry.as_ref().is_some_and(|g| g.matches(scene)) {
            self.geometry = Some(Geometry::upload(&self.dev.device, scene));
        }
        let mut out = Vec::with_capacity(requests.len());
        let mut start = 0;
        while start < requests.len() {
            let mut end = start;
            let mut px = 0usize;
            while end < requests.len() {
                let k = requests[end].camera.intrinsics;
                let n = (k.width * k.height) as usize;
                if end > start && px + n > MAX_PIXELS_PER_SUBMIT {
                    break;
                }
                px += n;
                end += 1;
            }
            out.extend(self.render_batch(scene, &requests[start..end])?);
            start = end;
        }
        Ok(out)
    }

    /// Depth-only renders of one mesh (object frame) from many camera poses `t_camera_object` (pose of the
    /// object in each camera's optical frame), e.g. SegICP's model candidates: the mesh is uploaded once
    /// and all views go through the device in as few submissions as the buffer limits allow. The item of
    /// every hit pixel is 0; labels are `class_id`.
    pub fn render_mesh_views(
        &mut self,
        mesh: &Arc<TriMesh>,
        class_id: u8,
        camera: &CameraModel,
        t_camera_object: &[Isometry3<f64>],
    ) -> Result<Vec<ViewBuffers>, GpuError> {
        // One item in a scene whose world frame is the object frame: T_world_camera = T_camera_object⁻¹.
        let scene = RenderScene {
            items: vec![RenderItem {
                name: "model".into(),
                mesh: mesh.clone(),
                t_world_item: Isometry3::identity(),
                class_id,
                instance_id: 1,
                color: [1.0; 3],
                texture: None,
                is_robot: false,
                backface_culling: false,
            }],
            ..Default::default()
        };
        let requests: Vec<ViewRequest> = t_camera_object
            .iter()
            .map(|t| ViewRequest {
                camera: *camera,
                t_world_camera: t.inverse(),
                opts: RenderOptions::depth_only(),
            })
            .collect();
        self.render_views(&scene, &requests)
    }

    /// The device rays of `camera` (built on first use; a few cameras are kept).
    fn camera_rays(&mut self, camera: &CameraModel) -> usize {
        if let Some(i) = self.cameras.iter().position(|c| c.camera == *camera) {
            return i;
        }
        let layout = LayoutCache::global().get(camera);
        let k = camera.intrinsics;
        let mut r2max = 0.0f64;
        let mut b = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
        let rays: Vec<[f32; 2]> = layout
            .pixel_xn
            .iter()
            .map(|x| {
                r2max = r2max.max(x[0] * x[0] + x[1] * x[1]);
                let (u, v) = (k.fx * x[0] + k.cx, k.fy * x[1] + k.cy);
                b = [b[0].min(u), b[1].min(v), b[2].max(u), b[3].max(v)];
                [x[0] as f32, x[1] as f32]
            })
            .collect();
        let rays = wgpu::util::DeviceExt::create_buffer_init(
            &self.dev.device,
            &wgpu::util::BufferInitDescriptor {
                label: Some("rays"),
                contents: if rays.is_empty() { &[0u8; 16] } else { bytemuck::cast_slice(&rays) },
                usage: wgpu::BufferUsages::STORAGE,
            },
        );
        if self.cameras.len() >= 8 {
            self.cameras.remove(0);
        }
        self.cameras.push(CameraRays { camera: *camera, rays, r2max: 1.5 * r2max, bounds: b });
        self.cameras.len() - 1
    }

    /// Texels covering `bounds` (pixel coordinates `[u_min, v_min, u_max, v_max]`) with one pixel of
    /// margin, so that the 3x3 gather never leaves the texture.
    fn vis_frame(&self, bounds: [f64; 4]) -> VisFrame {
        let s = self.options.supersample.max(1) as f64;
        let ou = bounds[0].floor() - 1.0;
        let ov = bounds[1].floor() - 1.0;
        let w = ((bounds[2] - ou) * s).ceil() as u32 + 2;
        let h = ((bounds[3] - ov) * s).ceil() as u32 + 2;
        VisFrame { ou, ov, w, h }
    }

    fn render_batch(
        &mut self,
        scene: &RenderScene,
        requests: &[ViewRequest],
    ) -> Result<Vec<ViewBuffers>, GpuError> {
        let cams: Vec<usize> = requests.iter().map(|r| self.camera_rays(&r.camera)).collect();
        // Per view: the distorted-space frame (the image) and the ideal-space frame (the undistorted samples).
        let frames: Vec<VisFrame> = requests
            .iter()
            .map(|r| {
                let k = r.camera.intrinsics;
                self.vis_frame([0.0, 0.0, k.width as f64 - 1.0, k.height as f64 - 1.0])
            })
            .collect();
        let ideal_frames: Vec<VisFrame> =
            cams.iter().map(|&c| self.vis_frame(self.cameras[c].bounds)).collect();
        let max_dim = self.dev.limits.max_texture_dimension_2d;
        let (vw, vh) = frames.iter().chain(&ideal_frames).fold((1, 1), |(a, b), f| (a.max(f.w), b.max(f.h)));
        if vw > max_dim || vh > max_dim {
            return Err(GpuError::TooLarge { needed: vw.max(vh) as u64, limit: max_dim as u64 });
        }
        let n_items = scene.items.len().max(1);
        let pixel_base: Vec<usize> = requests
            .iter()
            .scan(0usize, |acc, r| {
                let b = *acc;
                *acc += (r.camera.intrinsics.width * r.camera.intrinsics.height) as usize;
                Some(b)
            })
            .collect();
        let total_px: usize =
            requests.iter().map(|r| (r.camera.intrinsics.width * r.camera.intrinsics.height) as usize).sum();
        let limit = self.dev.limits.max_storage_buffer_binding_size;
        let nd_bytes = (total_px as u64 * 16).max(16);
        if nd_bytes > limit {
            return Err(GpuError::TooLarge { needed: nd_bytes, limit });
        }
        let device = self.dev.device.clone();
        let queue = self.dev.queue.clone();

        // Transforms T_camera_item of every view, f32 column-major.
        let mut transforms: Vec<[f32; 16]> = Vec::with_capacity(requests.len() * n_items);
        for r in requests {
            let t_camera_world = r.t_world_camera.inverse();
            for it in &scene.items {
                let m = (t_camera_world * it.t_world_item).to_homogeneous();
                let mut a = [0f32; 16];
                for (j, v) in m.as_slice().iter().enumerate() {
                    a[j] = *v as f32;
                }
                transforms.push(a);
            }
            if scene.items.is_empty() {
                transforms.push([0.0; 16]);
            }
        }
        let t_buf = ensure_buffer(
            &mut self.scratch.transforms,
            &device,
            "transforms",
            (transforms.len() * 64) as u64,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        );
        queue.write_buffer(&t_buf, 0, bytemuck::cast_slice(&transforms));

        // Uniforms: per view a visibility block and a resolve block, each at an aligned offset.
        let align = (self.dev.limits.min_uniform_buffer_offset_alignment as usize).max(256);
        let mut uniforms = vec![0u8; 3 * align * requests.len()];
        let s = self.options.supersample.max(1) as f64;
        for (i, (r, (f, fi))) in requests.iter().zip(frames.iter().zip(&ideal_frames)).enumerate() {
            let k = r.camera.intrinsics;
            let (w, h) = (vw as f64, vh as f64);
            let dist = r.camera.distortion;
            // Texel centre i sits at pixel u = ou + i / s, i.e. framebuffer x = (u - ou) s + 0.5.
            let mut vis = VisUniform {
                fx: k.fx as f32,
                fy: k.fy as f32,
                cx: k.cx as f32,
                cy: k.cy as f32,
                ndc_sx: (2.0 * s / w) as f32,
                ndc_tx: (2.0 * (0.5 - f.ou * s) / w - 1.0) as f32,
                ndc_sy: (-2.0 * s / h) as f32,
                ndc_ty: (1.0 - 2.0 * (0.5 - f.ov * s) / h) as f32,
                k1: dist.k1 as f32,
                k2: dist.k2 as f32,
                p1: dist.p1 as f32,
                p2: dist.p2 as f32,
                k3: dist.k3 as f32,
                r2max: self.cameras[cams[i]].r2max as f32,
                near_m: r.opts.near_m as f32,
                far_m: r.opts.far_m as f32,
                transform_base: (i * n_items) as u32,
                pad: [0; 3],
            };
            let o = 3 * align * i;
            uniforms[o..o + std::mem::size_of::<VisUniform>()].copy_from_slice(bytemuck::bytes_of(&vis));
            // The same without distortion, on the ideal frame.
            vis.ndc_tx = (2.0 * (0.5 - fi.ou * s) / w - 1.0) as f32;
            vis.ndc_ty = (1.0 - 2.0 * (0.5 - fi.ov * s) / h) as f32;
            (vis.k1, vis.k2, vis.p1, vis.p2, vis.k3) = (0.0, 0.0, 0.0, 0.0, 0.0);
            let o = o + align;
            uniforms[o..o + std::mem::size_of::<VisUniform>()].copy_from_slice(bytemuck::bytes_of(&vis));
            let res = ResolveUniform {
                width: k.width,
                height: k.height,
                vis_w: vw,
                vis_h: vh,
                fx: k.fx as f32,
                fy: k.fy as f32,
                cx: k.cx as f32,
                cy: k.cy as f32,
                ou: f.ou as f32,
                ov: f.ov as f32,
                scale: s as f32,
                near_m: r.opts.near_m as f32,
                far_m: r.opts.far_m as f32,
                transform_base: (i * n_items) as u32,
                out_base: pixel_base[i] as u32,
                small_px: SMALL_TRIANGLE_PX as f32,
                ou_ideal: fi.ou as f32,
                ov_ideal: fi.ov as f32,
                use_ideal: !dist.is_zero() as u32,
                pad0: 0,
            };
            let o = 3 * align * i + 2 * align;
            uniforms[o..o + std::mem::size_of::<ResolveUniform>()].copy_from_slice(bytemuck::bytes_of(&res));
        }
        let u_buf = ensure_buffer(
            &mut self.scratch.uniforms,
            &device,
            "uniforms",
            uniforms.len() as u64,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        queue.write_buffer(&u_buf, 0, &uniforms);

        let tri_bytes = (total_px as u64 * 4).max(16);
        let out_tri = ensure_buffer(
            &mut self.scratch.out_tri,
            &device,
            "out_tri",
            tri_bytes,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        );
        let out_nd = ensure_buffer(
            &mut self.scratch.out_nd,
            &device,
            "out_nd",
            nd_bytes,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        );
        let staging = ensure_buffer(
            &mut self.scratch.staging,
            &device,
            "staging",
            tri_bytes + nd_bytes,
            wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        );
        let (vis_tex, ideal_tex, depth_tex) = match &self.scratch.vis {
            Some((a, i, b, w, h)) if *w == vw && *h == vh => (a.clone(), i.clone(), b.clone()),
            _ => {
                let mk = |label, format, usage| {
                    device.create_texture(&wgpu::TextureDescriptor {
                        label: Some(label),
                        size: wgpu::Extent3d { width: vw, height: vh, depth_or_array_layers: 1 },
                        mip_level_count: 1,
                        sample_count: 1,
                        dimension: wgpu::TextureDimension::D2,
                        format,
                        usage,
                        view_formats: &[],
                    })
                };
                let a = mk(
                    "visibility",
                    wgpu::TextureFormat::R32Uint,
                    wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                );
                let b =
                    mk("depth", wgpu::TextureFormat::Depth32Float, wgpu::TextureUsages::RENDER_ATTACHMENT);
                let i = mk(
                    "visibility ideal",
                    wgpu::TextureFormat::R32Uint,
                    wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                );
                self.scratch.vis = Some((a.clone(), i.clone(), b.clone(), vw, vh));
                (a, i, b)
            }
        };
        let vis_view = vis_tex.create_view(&Default::default());
        let ideal_view = ideal_tex.create_view(&Default::default());
        let depth_view = depth_tex.create_view(&Default::default());
        let geo = self.geometry.as_ref().expect("uploaded above");
        let ubind = |offset: usize, size: usize| {
            wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &u_buf,
                offset: offset as u64,
                size: std::num::NonZeroU64::new(size as u64),
            })
        };
        let mut enc =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("render") });
        for (i, r) in requests.iter().enumerate() {
            let vis_bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("visibility"),
                layout: &self.vis_layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: geo.positions.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: geo.indices.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 2, resource: geo.tri_item.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 3, resource: t_buf.as_entire_binding() },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: ubind(3 * align * i, std::mem::size_of::<VisUniform>()),
                    },
                ],
            });
            let ideal_bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("visibility ideal"),
                layout: &self.vis_layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: geo.positions.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: geo.indices.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 2, resource: geo.tri_item.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 3, resource: t_buf.as_entire_binding() },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: ubind(3 * align * i + align, std::mem::size_of::<VisUniform>()),
                    },
                ],
            });
            let res_bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("resolve"),
                layout: &self.resolve_layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: geo.positions.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: geo.indices.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 2, resource: geo.tri_item.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 3, resource: t_buf.as_entire_binding() },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: ubind(3 * align * i + 2 * align, std::mem::size_of::<ResolveUniform>()),
                    },
                    wgpu::BindGroupEntry {
                        binding: 5,
                        resource: wgpu::BindingResource::TextureView(&vis_view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 6,
                        resource: self.cameras[cams[i]].rays.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry { binding: 7, resource: out_tri.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 8, resource: out_nd.as_entire_binding() },
                    wgpu::BindGroupEntry {
                        binding: 9,
                        resource: wgpu::BindingResource::TextureView(&ideal_view),
                    },
                ],
            });
            let distorted = !r.camera.distortion.is_zero();
            let passes = [(&vis_view, &vis_bg, true), (&ideal_view, &ideal_bg, distorted)];
            for (target, bg, _) in passes.into_iter().filter(|p| p.2) {
                {
                    let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                        label: Some("visibility"),
                        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                            view: target,
                            depth_slice: None,
                            resolve_target: None,
                            ops: wgpu::Operations {
                                load: wgpu::LoadOp::Clear(wgpu::Color {
                                    r: NONE as f64,
                                    g: 0.0,
                                    b: 0.0,
                                    a: 0.0,
                                }),
                                store: wgpu::StoreOp::Store,
                            },
                        })],
                        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                            view: &depth_view,
                            depth_ops: Some(wgpu::Operations {
                                load: wgpu::LoadOp::Clear(1.0),
                                store: wgpu::StoreOp::Store,
                            }),
                            stencil_ops: None,
                        }),
                        timestamp_writes: None,
                        occlusion_query_set: None,
                        multiview_mask: None,
                    });
                    if geo.num_triangles > 0 {
                        pass.set_pipeline(&self.vis_pipeline);
                        pass.set_bind_group(0, bg, &[]);
                        pass.draw(0..3 * geo.num_triangles, 0..1);
                    }
                }
            }
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("resolve"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.resolve_pipeline);
                pass.set_bind_group(0, &res_bg, &[]);
                let k = r.camera.intrinsics;
                pass.dispatch_workgroups(k.width.div_ceil(8), k.height.div_ceil(8), 1);
            }
        }
        let tri_len = total_px as u64 * 4;
        let nd_len = total_px as u64 * 16;
        if total_px > 0 {
            enc.copy_buffer_to_buffer(&out_tri, 0, &staging, 0, tri_len);
            enc.copy_buffer_to_buffer(&out_nd, 0, &staging, tri_len, nd_len);
        }
        queue.submit([enc.finish()]);
        let (tri_host, nd_host) = if total_px > 0 {
            let slice = staging.slice(0..tri_len + nd_len);
            let (tx, rx) = std::sync::mpsc::channel();
            slice.map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| GpuError::Readback(e.to_string()))?;
            rx.recv()
                .map_err(|e| GpuError::Readback(e.to_string()))?
                .map_err(|e| GpuError::Readback(e.to_string()))?;
            let data = slice.get_mapped_range().map_err(|e| GpuError::Readback(e.to_string()))?;
            let tri: Vec<u32> = bytemuck::cast_slice(&data[..tri_len as usize]).to_vec();
            let nd: Vec<[f32; 4]> = bytemuck::cast_slice(&data[tri_len as usize..]).to_vec();
            drop(data);
            staging.unmap();
            (tri, nd)
        } else {
            (Vec::new(), Vec::new())
        };
        let geo = self.geometry.as_ref().expect("uploaded above");
        Ok(requests
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let n = (r.camera.intrinsics.width * r.camera.intrinsics.height) as usize;
                let b = pixel_base[i];
                finish(scene, r, &geo.tri_item_host, &tri_host[b..b + n], &nd_host[b..b + n])
            })
            .collect())
    }
}

/// Pixel outputs from the device's per-pixel triangle, normal and depth: labels from the triangle's item,
/// Lambert shading and textures exactly as in the CPU renderer.
fn finish(
    scene: &RenderScene,
    r: &ViewRequest,
    tri_item: &[u32],
    tri: &[u32],
    nd: &[[f32; 4]],
) -> ViewBuffers {
    let k = r.camera.intrinsics;
    let (w, h) = (k.width as usize, k.height as usize);
    let n = w * h;
    let opts = &r.opts;
    let mut depth_m = vec![0.0f32; n];
    let mut class_id = vec![0u8; n];
    let mut instance_id = vec![0u16; n];
    let mut item = vec![NO_ITEM; n];
    let mut normal_camera = if opts.normals { vec![[0.0f32; 3]; n] } else { Vec::new() };
    let mut rgb = if opts.shading { vec![scene.background_rgb; n] } else { Vec::new() };
    let layout = if opts.shading { Some(LayoutCache::global().get(&r.camera)) } else { None };
    let t_camera_world = r.t_world_camera.inverse();
    let t_camera_item: Vec<Isometry3<f64>> =
        scene.items.iter().map(|it| t_camera_world * it.t_world_item).collect();
    let lights: Vec<(Vector3<f32>, [f32; 3])> = scene
        .lights
        .iter()
        .map(|l| {
            let d = l.direction_world.try_normalize(1e-12).unwrap_or(Vector3::z());
            let to_light = -(r.t_world_camera.rotation.inverse() * d);
            (
                to_light.cast::<f32>(),
                [l.color[0] * l.intensity, l.color[1] * l.intensity, l.color[2] * l.intensity],
            )
        })
        .collect();
    let normal_rows: Vec<Option<&mut [[f32; 3]]>> = if opts.normals {
        normal_camera.chunks_mut(w).map(Some).collect()
    } else {
        (0..h).map(|_| None).collect()
    };
    let rgb_rows: Vec<Option<&mut [[f32; 3]]>> =
        if opts.shading { rgb.chunks_mut(w).map(Some).collect() } else { (0..h).map(|_| None).collect() };
    depth_m
        .par_chunks_mut(w)
        .zip(class_id.par_chunks_mut(w))
        .zip(instance_id.par_chunks_mut(w))
        .zip(item.par_chunks_mut(w))
        .zip(normal_rows.into_par_iter())
        .zip(rgb_rows.into_par_iter())
        .enumerate()
        .for_each(|(v, (((((depth, class), inst), items), mut normals), mut colours))| {
            for u in 0..w {
                let pix = v * w + u;
                let t = tri[pix];
                if t == NONE {
                    continue;
                }
                let ii = tri_item[t as usize] as usize;
                let it = &scene.items[ii];
                let [nx, ny, nz, z] = nd[pix];
                depth[u] = z;
                class[u] = it.class_id;
                inst[u] = it.instance_id;
                items[u] = ii as u32;
                if let Some(nr) = normals.as_deref_mut() {
                    nr[u] = [nx, ny, nz];
                }
                if let (Some(cr), Some(layout)) = (colours.as_deref_mut(), layout.as_ref()) {
                    let albedo = match &it.texture {
                        Some(tex) => {
                            let [xn, yn] = layout.pixel_xn[pix];
                            let z = z as f64;
                            let p_item =
                                t_camera_item[ii].inverse_transform_point(&Point3::new(xn * z, yn * z, z));
                            tex.albedo(it.color, &p_item)
                        }
                        None => it.color,
                    };
                    let nc = Vector3::new(nx, ny, nz);
                    let mut e = [scene.ambient; 3];
                    for (to_light, col) in &lights {
                        let lambert = nc.dot(to_light).max(0.0);
                        for ch in 0..3 {
                            e[ch] += lambert * col[ch];
                        }
                    }
                    cr[u] = [
                        (albedo[0] * e[0]).clamp(0.0, 1.0),
                        (albedo[1] * e[1]).clamp(0.0, 1.0),
                        (albedo[2] * e[2]).clamp(0.0, 1.0),
                    ];
                }
            }
        });
    ViewBuffers { width: k.width, height: k.height, depth_m, normal_camera, class_id, instance_id, item, rgb }
}
