//! Cheap procedural albedo textures, so that segmentation does not see only flat-coloured objects.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

/// An axis of the object frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// The object's x axis.
    X,
    /// The object's y axis.
    Y,
    /// The object's z axis.
    Z,
}

/// A procedural albedo pattern evaluated at points in the object frame (so it moves with the object).
/// Colours are linear RGB in 0..1; the object's base colour is the first colour of every pattern.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Texture {
    /// A 3-D checkerboard of cubes `cell_m` metres on a side, alternating the base colour and `color`.
    Checker {
        /// Cube side, metres.
        cell_m: f64,
        /// The second colour.
        color: [f32; 3],
    },
    /// Stripes across `axis`, `period_m` metres per pair, alternating the base colour and `color`.
    Stripes {
        /// Length of one base + one `color` stripe, metres.
        period_m: f64,
        /// The second colour.
        color: [f32; 3],
        /// The axis the stripes repeat along.
        axis: Axis,
    },
    /// Value noise with features about `cell_m` metres across, scaling the base colour by 1 ± `amplitude`.
    Noise {
        /// Feature size, metres.
        cell_m: f64,
        /// Relative brightness variation, 0..1.
        amplitude: f32,
        /// Pattern seed.
        seed: u64,
    },
}

impl Texture {
    /// The albedo at `p_object` (object frame, metres) for an object of colour `base`.
    pub fn albedo(&self, base: [f32; 3], p_object: &Point3<f64>) -> [f32; 3] {
        match self {
            Texture::Checker { cell_m, color } => {
                let c = |v: f64| (v / cell_m).floor() as i64;
                if (c(p_object.x) + c(p_object.y) + c(p_object.z)).rem_euclid(2) == 0 {
                    base
                } else {
                    *color
                }
            }
            Texture::Stripes { period_m, color, axis } => {
                let v = match axis {
                    Axis::X => p_object.x,
                    Axis::Y => p_object.y,
                    Axis::Z => p_object.z,
                };
                if (v / period_m).rem_euclid(1.0) < 0.5 {
                    base
                } else {
                    *color
                }
            }
            Texture::Noise { cell_m, amplitude, seed } => {
                let n = value_noise(p_object.x / cell_m, p_object.y / cell_m, p_object.z / cell_m, *seed);
                let k = 1.0 + amplitude * (2.0 * n as f32 - 1.0);
                base.map(|c| (c * k).clamp(0.0, 1.0))
            }
        }
    }
}

/// Hash of an integer lattice point to 0..1 (splitmix64 finaliser).
fn lattice(x: i64, y: i64, z: i64, seed: u64) -> f64 {
    let mut h = seed ^ (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    h ^= (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= (z as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^= h >> 31;
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Trilinearly interpolated lattice noise in 0..1 with a smoothstep fade.
fn value_noise(x: f64, y: f64, z: f64, seed: u64) -> f64 {
    let (x0, y0, z0) = (x.floor(), y.floor(), z.floor());
    let fade = |t: f64| t * t * (3.0 - 2.0 * t);
    let (fx, fy, fz) = (fade(x - x0), fade(y - y0), fade(z - z0));
    let (ix, iy, iz) = (x0 as i64, y0 as i64, z0 as i64);
    let mut acc = 0.0;
    for (dx, wx) in [(0, 1.0 - fx), (1, fx)] {
        for (dy, wy) in [(0, 1.0 - fy), (1, fy)] {
            for (dz, wz) in [(0, 1.0 - fz), (1, fz)] {
                acc += wx * wy * wz * lattice(ix + dx, iy + dy, iz + dz, seed);
            }
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_alternate_and_noise_is_bounded_and_seeded() {
        let base = [0.5, 0.5, 0.5];
        let white = [1.0, 1.0, 1.0];
        let checker = Texture::Checker { cell_m: 0.01, color: white };
        assert_eq!(checker.albedo(base, &Point3::new(0.005, 0.005, 0.005)), base);
        assert_eq!(checker.albedo(base, &Point3::new(0.015, 0.005, 0.005)), white);
        let stripes = Texture::Stripes { period_m: 0.02, color: white, axis: Axis::Z };
        assert_eq!(stripes.albedo(base, &Point3::new(0.0, 0.0, 0.005)), base);
        assert_eq!(stripes.albedo(base, &Point3::new(0.0, 0.0, 0.015)), white);
        let noise = Texture::Noise { cell_m: 0.01, amplitude: 0.3, seed: 1 };
        let other = Texture::Noise { cell_m: 0.01, amplitude: 0.3, seed: 2 };
        let mut differs = false;
        for i in 0..100 {
            let p = Point3::new(i as f64 * 0.0037, 0.001 * i as f64, 0.0);
            let a = noise.albedo(base, &p)[0];
            assert!((0.35 - 1e-6..=0.65 + 1e-6).contains(&a), "{a}");
            differs |= a != other.albedo(base, &p)[0];
        }
        assert!(differs);
    }
}
