//! `render_view`: one camera's depth, normals, labels and shaded colour.

use std::sync::{Arc, Mutex, OnceLock};

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;
use robots::CameraModel;

use super::layout::SampleLayout;
use super::raster::{project_vertices, rasterise, setup_triangles, SetupInput, TriSetup, NONE};
use super::scene::RenderScene;

/// Item index of a pixel that sees nothing.
pub const NO_ITEM: u32 = u32::MAX;

/// What to compute and where to clip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Near clipping distance along the optical axis, metres.
    pub near_m: f64,
    /// Far clipping distance along the optical axis, metres.
    pub far_m: f64,
    /// Compute camera-frame surface normals.
    pub normals: bool,
    /// Compute shaded RGB (Lambert + ambient).
    pub shading: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self { near_m: 0.05, far_m: 20.0, normals: true, shading: true }
    }
}

impl RenderOptions {
    /// Depth and labels only (no normals, no colour): the fastest mode, for model/candidate renders.
    pub fn depth_only() -> Self {
        Self { normals: false, shading: false, ..Self::default() }
    }
}

/// Per-pixel render output of one camera, row-major (`v * width + u`), pixel centres at integer (u, v).
#[derive(Clone, Debug, PartialEq)]
pub struct ViewBuffers {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Depth z along the optical axis in the camera frame, metres; 0 where the ray hits nothing.
    pub depth_m: Vec<f32>,
    /// Unit surface normal in the camera frame, turned towards the camera; zero where nothing is hit.
    /// Empty unless `RenderOptions::normals`.
    pub normal_camera: Vec<[f32; 3]>,
    /// Semantic label id (0 = background or nothing).
    pub class_id: Vec<u8>,
    /// Instance id (0 = nothing).
    pub instance_id: Vec<u16>,
    /// Index into `RenderScene::items` of the visible item, [`NO_ITEM`] for none.
    pub item: Vec<u32>,
    /// Shaded linear RGB in [0, 1]. Empty unless `RenderOptions::shading`.
    pub rgb: Vec<[f32; 3]>,
}

impl ViewBuffers {
    /// Pixel index of (u, v).
    pub fn index(&self, u: u32, v: u32) -> usize {
        (v * self.width + u) as usize
    }

    /// Number of pixels that see a surface.
    pub fn num_hits(&self) -> usize {
        self.depth_m.iter().filter(|&&z| z > 0.0).count()
    }
}

/// A small cache of sample layouts keyed by camera model (building one undistorts every pixel).
#[derive(Debug, Default)]
pub struct LayoutCache {
    entries: Mutex<Vec<Arc<SampleLayout>>>,
}

impl LayoutCache {
    /// Most layouts kept; the oldest is dropped beyond this.
    pub const CAPACITY: usize = 8;

    /// The layout of `camera`, built on first use.
    pub fn get(&self, camera: &CameraModel) -> Arc<SampleLayout> {
        {
            let entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(l) = entries.iter().find(|l| l.camera == *camera) {
                return l.clone();
            }
        }
        let layout = Arc::new(SampleLayout::new(camera));
        let mut entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
        if entries.len() >= Self::CAPACITY {
            entries.remove(0);
        }
        entries.push(layout.clone());
        layout
    }

    /// The process-wide cache used by [`render_view`].
    pub fn global() -> &'static LayoutCache {
        static GLOBAL: OnceLock<LayoutCache> = OnceLock::new();
        GLOBAL.get_or_init(LayoutCache::default)
    }
}

/// Renders `scene` from a camera at `t_world_camera` (pose of the optical camera frame in the world),
/// with the lens distortion of `camera` applied exactly (every pixel samples the ray through its centre).
pub fn render_view(
    scene: &RenderScene,
    camera: &CameraModel,
    t_world_camera: &Isometry3<f64>,
    opts: &RenderOptions,
) -> ViewBuffers {
    let layout = LayoutCache::global().get(camera);
    render_view_with_layout(scene, &layout, t_world_camera, opts)
}

/// [`render_view`] with an explicit sample layout (for callers that manage their own cache).
pub fn render_view_with_layout(
    scene: &RenderScene,
    layout: &SampleLayout,
    t_world_camera: &Isometry3<f64>,
    opts: &RenderOptions,
) -> ViewBuffers {
    let t_camera_world = t_world_camera.inverse();
    let t_camera_item: Vec<Isometry3<f64>> =
        scene.items.iter().map(|it| t_camera_world * it.t_world_item).collect();
    let verts_camera: Vec<Vec<Point3<f64>>> = scene
        .items
        .par_iter()
        .zip(t_camera_item.par_iter())
        .map(|(it, t)| {
            let r = *t.rotation.to_rotation_matrix().matrix();
            let o = t.translation.vector;
            it.mesh.vertices.iter().map(|p| Point3::from(r * p.coords + o)).collect()
        })
        .collect();
    let verts_pixel: Vec<Vec<[f64; 2]>> =
        verts_camera.par_iter().map(|v| project_vertices(v, layout)).collect();
    let input = SetupInput {
        verts_camera: &verts_camera,
        verts_pixel: &verts_pixel,
        triangles: scene.items.iter().map(|it| it.mesh.triangles.as_slice()).collect(),
        cull_back: scene.items.iter().map(|it| it.backface_culling).collect(),
        near_m: opts.near_m,
    };
    let setups = setup_triangles(&input, layout);
    let winner = rasterise(&setups, layout, opts.far_m);
    resolve(scene, layout, t_world_camera, &t_camera_item, &setups, &winner, opts)
}

/// Turns the winning triangle of each sample into pixel outputs: f64 depth from the triangle's plane along
/// the pixel's ray, the normal, labels and shading.
fn resolve(
    scene: &RenderScene,
    layout: &SampleLayout,
    t_world_camera: &Isometry3<f64>,
    t_camera_item: &[Isometry3<f64>],
    setups: &[TriSetup],
    winner: &[u32],
    opts: &RenderOptions,
) -> ViewBuffers {
    let k = layout.camera.intrinsics;
    let (w, h) = (k.width as usize, k.height as usize);
    let n = w * h;
    let mut depth_m = vec![0.0f32; n];
    let mut class_id = vec![0u8; n];
    let mut instance_id = vec![0u16; n];
    let mut item = vec![NO_ITEM; n];
    let mut normal_camera = if opts.normals { vec![[0.0f32; 3]; n] } else { Vec::new() };
    let mut rgb = if opts.shading { vec![scene.background_rgb; n] } else { Vec::new() };
    let r_world_camera = t_world_camera.rotation;
    let pinhole = layout.camera.distortion.is_zero();
    let lights: Vec<(Vector3<f32>, [f32; 3])> = scene
        .lights
        .iter()
        .map(|l| {
            let d = l.direction_world.try_normalize(1e-12).unwrap_or(Vector3::z());
            // Light direction in the camera frame, pointing towards the light.
            let to_light = -(r_world_camera.inverse() * d);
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
                let s = layout.pixel_sample[pix] as usize;
                let win = winner[s];
                if win == NONE {
                    continue;
                }
                let t = &setups[win as usize];
                let [su, sv] = if pinhole { [u as f64, v as f64] } else { layout.sample_uv[s] };
                let z = 1.0 / (t.pa * su + t.pb * sv + t.pc);
                let ii = t.item as usize;
                let it = &scene.items[ii];
                depth[u] = z as f32;
                class[u] = it.class_id;
                inst[u] = it.instance_id;
                items[u] = t.item;
                if let Some(nr) = normals.as_deref_mut() {
                    nr[u] = t.normal_camera;
                }
                if let Some(cr) = colours.as_deref_mut() {
                    let albedo = match &it.texture {
                        Some(tex) => {
                            let [xn, yn] = layout.pixel_xn[pix];
                            let p_item =
                                t_camera_item[ii].inverse_transform_point(&Point3::new(xn * z, yn * z, z));
                            tex.albedo(it.color, &p_item)
                        }
                        None => it.color,
                    };
                    let nc = Vector3::from(t.normal_camera);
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
