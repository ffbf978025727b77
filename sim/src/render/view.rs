//! `render_view`: one camera's depth, normals, labels and shaded colour.

use std::sync::{Arc, Mutex, OnceLock};

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use rayon::prelude::*;
use robots::CameraModel;

use super::layout::SampleLayout;
use super::raster::{rasterise, setup_triangles, SetupInput, NO_PRIM};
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

/// Per item: the transform into the camera frame.
struct ItemInCamera {
    r_camera_item: Matrix3<f64>,
    t_camera_item: Vector3<f64>,
}

/// [`render_view`] with an explicit sample layout (for callers that manage their own cache).
pub fn render_view_with_layout(
    scene: &RenderScene,
    layout: &SampleLayout,
    t_world_camera: &Isometry3<f64>,
    opts: &RenderOptions,
) -> ViewBuffers {
    let t_camera_world = t_world_camera.inverse();
    let placed: Vec<ItemInCamera> = scene
        .items
        .iter()
        .map(|it| {
            let t = t_camera_world * it.t_world_item;
            ItemInCamera {
                r_camera_item: *t.rotation.to_rotation_matrix().matrix(),
                t_camera_item: t.translation.vector,
            }
        })
        .collect();
    let verts_camera: Vec<Vec<Point3<f64>>> = scene
        .items
        .par_iter()
        .zip(placed.par_iter())
        .map(|(it, pc)| {
            it.mesh
                .vertices
                .iter()
                .map(|p| Point3::from(pc.r_camera_item * p.coords + pc.t_camera_item))
                .collect()
        })
        .collect();
    let mut prim_offsets = Vec::with_capacity(scene.items.len() + 1);
    let mut acc = 0u32;
    for it in &scene.items {
        prim_offsets.push(acc);
        acc += it.mesh.triangles.len() as u32;
    }
    prim_offsets.push(acc);
    let input = SetupInput {
        verts_camera: &verts_camera,
        triangles: scene.items.iter().map(|it| it.mesh.triangles.as_slice()).collect(),
        prim_offsets: &prim_offsets,
        near_m: opts.near_m,
    };
    let setups = setup_triangles(&input, layout);
    let (_inv_z, prim) = rasterise(&setups, layout, opts.far_m);
    resolve(scene, layout, t_world_camera, &placed, &prim_offsets, &prim, opts)
}

/// Turns the winning primitive of each sample into pixel outputs: exact f64 depth from the triangle's plane
/// along the pixel's ray, the normal, labels and shading.
fn resolve(
    scene: &RenderScene,
    layout: &SampleLayout,
    t_world_camera: &Isometry3<f64>,
    placed: &[ItemInCamera],
    prim_offsets: &[u32],
    prim: &[u32],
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
    let r_world_camera = *t_world_camera.rotation.to_rotation_matrix().matrix();
    let lights: Vec<(Vector3<f64>, [f32; 3])> = scene
        .lights
        .iter()
        .map(|l| {
            let d = l.direction_world.try_normalize(1e-12).unwrap_or(Vector3::z());
            (-d, [l.color[0] * l.intensity, l.color[1] * l.intensity, l.color[2] * l.intensity])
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
                let p = prim[layout.pixel_sample[pix] as usize];
                if p == NO_PRIM {
                    continue;
                }
                let ii = prim_offsets.partition_point(|&o| o <= p) - 1;
                let it = &scene.items[ii];
                let pc = &placed[ii];
                let tri = it.mesh.triangles[(p - prim_offsets[ii]) as usize];
                let a = it.mesh.vertices[tri[0] as usize];
                let b = it.mesh.vertices[tri[1] as usize];
                let c = it.mesh.vertices[tri[2] as usize];
                let n_item = (b - a).cross(&(c - a));
                let n_cam = pc.r_camera_item * n_item;
                let d = n_cam.dot(&(pc.r_camera_item * a.coords + pc.t_camera_item));
                let [xn, yn] = layout.pixel_xn[pix];
                let ray = Vector3::new(xn, yn, 1.0);
                let denom = n_cam.dot(&ray);
                let z = d / denom;
                if !(z.is_finite() && z > 0.0) {
                    continue; // grazing to within rounding: treat as a miss rather than report garbage
                }
                depth[u] = z as f32;
                class[u] = it.class_id;
                inst[u] = it.instance_id;
                items[u] = ii as u32;
                let mut unit = n_cam.try_normalize(0.0).unwrap_or(Vector3::z());
                if unit.dot(&ray) > 0.0 {
                    unit = -unit;
                }
                if let Some(nr) = normals.as_deref_mut() {
                    nr[u] = [unit.x as f32, unit.y as f32, unit.z as f32];
                }
                if let Some(cr) = colours.as_deref_mut() {
                    let p_cam = ray * z;
                    let p_item = Point3::from(pc.r_camera_item.transpose() * (p_cam - pc.t_camera_item));
                    let albedo = match &it.texture {
                        Some(tex) => tex.albedo(it.color, &p_item),
                        None => it.color,
                    };
                    let n_world = r_world_camera * unit;
                    let mut e = [scene.ambient; 3];
                    for (to_light, col) in &lights {
                        let lambert = n_world.dot(to_light).max(0.0) as f32;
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
