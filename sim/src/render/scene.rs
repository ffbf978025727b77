//! What the renderer draws: meshes placed in the world, with their labels and materials, and the lights.

use std::sync::Arc;

use nalgebra::{Isometry3, Vector3};
use scenes::TriMesh;

/// One mesh instance in the world.
#[derive(Clone, Debug)]
pub struct RenderItem {
    /// Name written into ground truth (object name, or the robot link name).
    pub name: String,
    /// The mesh, in the item's own frame (metres).
    pub mesh: Arc<TriMesh>,
    /// Pose of the item frame in the world, `T_world_item`.
    pub t_world_item: Isometry3<f64>,
    /// Semantic label id (`scenes::ObjectClass::id`).
    pub class_id: u8,
    /// Instance id written into instance images (0 is reserved for "nothing").
    pub instance_id: u16,
    /// Diffuse albedo, linear RGB in [0, 1].
    pub color: [f32; 3],
    /// Optional surface pattern modulating `color`.
    pub texture: Option<ItemTexture>,
    /// True for robot links (ground truth lists only the other items as objects).
    pub is_robot: bool,
    /// Skip triangles facing away from the camera. Only correct for closed, outward-wound meshes (their back
    /// faces are always hidden behind front faces); see [`is_closed`]. Open meshes (a funnel, a plane) need
    /// `false` so that both sides render.
    pub backface_culling: bool,
}

/// True when every edge of the mesh is shared by exactly two triangles that traverse it in opposite
/// directions: a closed, consistently wound surface, for which back-face culling is safe.
pub fn is_closed(mesh: &TriMesh) -> bool {
    let mut edges: Vec<(u32, u32)> = Vec::with_capacity(mesh.triangles.len() * 3);
    for t in &mesh.triangles {
        for i in 0..3 {
            edges.push((t[i], t[(i + 1) % 3]));
        }
    }
    edges.sort_unstable();
    if edges.windows(2).any(|w| w[0] == w[1]) {
        return false; // an edge traversed twice in the same direction: inconsistent winding or non-manifold
    }
    edges.iter().all(|&(a, b)| edges.binary_search(&(b, a)).is_ok())
}

/// A procedural surface pattern, evaluated at the surface point in the item frame (so it moves with the item).
#[derive(Clone, Debug, PartialEq)]
pub enum ItemTexture {
    /// A 3-D checkerboard of cubes with side `cell_m` metres, alternating `color` and `other`.
    Checker {
        /// Cube side, metres.
        cell_m: f64,
        /// The second colour, linear RGB.
        other: [f32; 3],
    },
    /// Seeded value noise: albedo scaled by a factor in `[1 - amplitude, 1 + amplitude]`, with features of
    /// about `scale_m` metres.
    Noise {
        /// Feature size, metres.
        scale_m: f64,
        /// Relative albedo variation.
        amplitude: f32,
        /// Seed of the noise lattice.
        seed: u64,
    },
    /// A grey image printed on a plane of the item (a calibration target): the surface point is projected
    /// onto the plane through `origin_m` spanned by the unit vectors `u_axis` (image columns) and `v_axis`
    /// (image rows), item frame; the image covers `size_m` = (along u, along v) metres from the origin, texel
    /// (i, j) the square `[i, i+1) x [j, j+1)` of `size_m / image size`; bilinear sampling between texel
    /// centres. Albedo = `color` x grey / 255; outside the image, `color`.
    Planar {
        /// The printed image (0 = black ink, 255 = white).
        image: Arc<image::GrayImage>,
        /// Item-frame position of the image's top-left corner (m).
        origin_m: [f64; 3],
        /// Item-frame unit direction of increasing column.
        u_axis: [f64; 3],
        /// Item-frame unit direction of increasing row.
        v_axis: [f64; 3],
        /// Printed size (m) along u and v.
        size_m: [f64; 2],
    },
}

impl ItemTexture {
    /// The albedo at a surface point `p_item` (item frame, metres) for base colour `color`.
    pub fn albedo(&self, color: [f32; 3], p_item: &nalgebra::Point3<f64>) -> [f32; 3] {
        match self {
            ItemTexture::Checker { cell_m, other } => {
                let c = |x: f64| (x / cell_m).floor() as i64;
                if (c(p_item.x) + c(p_item.y) + c(p_item.z)).rem_euclid(2) == 0 {
                    color
                } else {
                    *other
                }
            }
            ItemTexture::Noise { scale_m, amplitude, seed } => {
                let f = 1.0 + amplitude * (2.0 * value_noise(p_item.coords / *scale_m, *seed) - 1.0);
                [color[0] * f, color[1] * f, color[2] * f]
            }
            ItemTexture::Planar { image, origin_m, u_axis, v_axis, size_m } => {
                let d = p_item.coords - Vector3::from(*origin_m);
                let (w, h) = (image.width() as f64, image.height() as f64);
                let s = d.dot(&Vector3::from(*u_axis)) / size_m[0] * w - 0.5;
                let t = d.dot(&Vector3::from(*v_axis)) / size_m[1] * h - 0.5;
                if !(s > -0.5 && t > -0.5 && s < w - 0.5 && t < h - 0.5) {
                    return color;
                }
                let texel = |i: f64, j: f64| {
                    let (i, j) = (i.clamp(0.0, w - 1.0) as u32, j.clamp(0.0, h - 1.0) as u32);
                    image.get_pixel(i, j).0[0] as f32
                };
                let (i0, j0) = (s.floor(), t.floor());
                let (fs, ft) = ((s - i0) as f32, (t - j0) as f32);
                let g = (1.0 - ft) * ((1.0 - fs) * texel(i0, j0) + fs * texel(i0 + 1.0, j0))
                    + ft * ((1.0 - fs) * texel(i0, j0 + 1.0) + fs * texel(i0 + 1.0, j0 + 1.0));
                let f = g / 255.0;
                [color[0] * f, color[1] * f, color[2] * f]
            }
        }
    }
}

/// Trilinear value noise in [0, 1] on the integer lattice, hashed from the seed (no state, so it is the same
/// on every call and thread).
fn value_noise(p: Vector3<f64>, seed: u64) -> f32 {
    let base = p.map(f64::floor);
    let f = p - base;
    let s = f.map(|t| t * t * (3.0 - 2.0 * t));
    let hash = |x: i64, y: i64, z: i64| {
        let mut h = seed ^ 0x9E37_79B9_7F4A_7C15;
        for v in [x, y, z] {
            h = (h ^ v as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            h ^= h >> 31;
        }
        (h >> 40) as f32 / (1u64 << 24) as f32
    };
    let (x, y, z) = (base.x as i64, base.y as i64, base.z as i64);
    let mut acc = 0.0f32;
    for (dx, wx) in [(0, 1.0 - s.x), (1, s.x)] {
        for (dy, wy) in [(0, 1.0 - s.y), (1, s.y)] {
            for (dz, wz) in [(0, 1.0 - s.z), (1, s.z)] {
                acc += (wx * wy * wz) as f32 * hash(x + dx, y + dy, z + dz);
            }
        }
    }
    acc
}

/// A directional light (sun-like: parallel rays).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Direction the light travels, in the world frame (unit vector; e.g. (0, 0, -1) shines straight down).
    pub direction_world: Vector3<f64>,
    /// Irradiance scale, multiplied with the albedo (1 = full albedo at normal incidence).
    pub intensity: f32,
    /// Light colour, linear RGB.
    pub color: [f32; 3],
}

/// A scene ready to render: items in the world plus lighting.
#[derive(Clone, Debug, Default)]
pub struct RenderScene {
    /// Everything drawn.
    pub items: Vec<RenderItem>,
    /// Ambient light level, added to the Lambert term (0..1).
    pub ambient: f32,
    /// Directional lights.
    pub lights: Vec<DirectionalLight>,
    /// Colour of pixels that see nothing, linear RGB.
    pub background_rgb: [f32; 3],
}

impl RenderScene {
    /// Total number of triangles over all items.
    pub fn num_triangles(&self) -> usize {
        self.items.iter().map(|i| i.mesh.num_triangles()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_noise_is_bounded_and_deterministic() {
        for i in 0..200 {
            let p = Vector3::new(i as f64 * 0.37, -(i as f64) * 0.11, 0.5 * i as f64);
            let a = value_noise(p, 7);
            assert!((0.0..=1.0).contains(&a));
            assert_eq!(a, value_noise(p, 7));
        }
        let p = Vector3::new(0.3, 0.2, 0.1);
        assert_ne!(value_noise(p, 1), value_noise(p, 2));
    }
}
