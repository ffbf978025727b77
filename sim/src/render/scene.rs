//! What the renderer draws: meshes placed in the world, with their labels and materials, and the lights.

use std::sync::Arc;

use image::GrayImage;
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

/// A surface pattern, evaluated at the surface point in the item frame (so it moves with the item).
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
    /// A grey image printed on a plane of the item (a label, a calibration target): albedo = colour × the
    /// bilinearly sampled image value / 255; outside the print the plain colour.
    Planar {
        /// The printed image (row 0 at `origin_m`, columns along `u_axis`).
        image: Arc<GrayImage>,
        /// Item-frame position of the image's top-left corner (outer corner of texel (0, 0)), metres.
        origin_m: [f64; 3],
        /// Unit item-frame direction of image columns (+u).
        u_axis: [f64; 3],
        /// Unit item-frame direction of image rows (+v).
        v_axis: [f64; 3],
        /// Printed width and height, metres.
        size_m: [f64; 2],
    },
    /// A pattern from a scene file ([`scenes::Texture`]: checker, stripes, noise).
    Scene(scenes::Texture),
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
                // Texel centres at half-integers: continuous image coordinates minus 0.5.
                let x = d.dot(&Vector3::from(*u_axis)) / size_m[0] * w - 0.5;
                let y = d.dot(&Vector3::from(*v_axis)) / size_m[1] * h - 0.5;
                if !(x >= -0.5 && y >= -0.5 && x <= w - 0.5 && y <= h - 0.5) {
                    return color;
                }
                let (x0, y0) = (x.floor(), y.floor());
                let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
                let at = |a: f64, b: f64| {
                    let (a, b) = (a.clamp(0.0, w - 1.0) as u32, b.clamp(0.0, h - 1.0) as u32);
                    image.get_pixel(a, b)[0] as f32 / 255.0
                };
                let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1.0, y0) * fx;
                let bottom = at(x0, y0 + 1.0) * (1.0 - fx) + at(x0 + 1.0, y0 + 1.0) * fx;
                let g = top * (1.0 - fy) + bottom * fy;
                [color[0] * g, color[1] * g, color[2] * g]
            }
            ItemTexture::Scene(t) => t.albedo(color, p_item),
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
    fn planar_texture_samples_the_print() {
        let mut img = GrayImage::new(4, 2);
        img.put_pixel(3, 1, image::Luma([255]));
        let t = ItemTexture::Planar {
            image: Arc::new(img),
            origin_m: [0.0; 3],
            u_axis: [1.0, 0.0, 0.0],
            v_axis: [0.0, 1.0, 0.0],
            size_m: [0.4, 0.2],
        };
        let at = |x: f64, y: f64| t.albedo([1.0; 3], &nalgebra::Point3::new(x, y, 0.0))[0];
        assert!((at(0.35, 0.15) - 1.0).abs() < 1e-6); // centre of texel (3, 1)
        assert!(at(0.05, 0.05).abs() < 1e-6); // texel (0, 0)
        assert!((at(0.3, 0.15) - 0.5).abs() < 1e-6); // half way between texels 2 and 3
        assert_eq!(at(0.5, 0.1), 1.0); // off the print
    }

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
