//! Voxel-grid down-sampling.

use super::{CloudError, PointCloud};
use nalgebra::{Point3, Vector3};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A multiply-rotate hasher for voxel keys (the default SipHash costs more than the rest of the pass). Not
/// for keys an adversary chooses.
#[derive(Default)]
pub(crate) struct VoxelHasher(u64);

impl Hasher for VoxelHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        // Eight bytes at a time (an `[i64; 3]` key arrives as one 24-byte write), the rest one by one.
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            self.write_u64(u64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]));
        }
        for &b in chunks.remainder() {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
}

/// `x.floor() as i64` (the same value for every input, NaN and infinities included) without the libm call
/// `f64::floor` is on baseline x86-64: truncate, then step down for negative non-integers.
#[inline(always)]
pub(crate) fn floor_to_i64(x: f64) -> i64 {
    let t = x as i64;
    t.saturating_sub(((t as f64) > x) as i64)
}

/// A `HashMap` with [`VoxelHasher`].
pub(crate) type VoxelMap<K, V> = HashMap<K, V, BuildHasherDefault<VoxelHasher>>;

/// Replaces the points in each cubic voxel of side `voxel_m` (metres, grid anchored at the frame origin) by their
/// mean; normals are averaged and renormalised, labels take the first point's. Output order follows the first
/// point of each voxel, so the result is deterministic.
pub fn voxel_downsample(cloud: &PointCloud, voxel_m: f64) -> Result<PointCloud, CloudError> {
    if !(voxel_m > 0.0 && voxel_m.is_finite()) {
        return Err(CloudError::InvalidParameter {
            name: "voxel_m",
            value: voxel_m,
            why: "must be positive",
        });
    }
    let inv = 1.0 / voxel_m;
    let mut slot: VoxelMap<u64, usize> =
        VoxelMap::with_capacity_and_hasher(cloud.len() / 4, Default::default());
    let mut sum_p: Vec<Vector3<f64>> = Vec::new();
    let mut sum_n: Vec<Vector3<f64>> = Vec::new();
    let mut count: Vec<u32> = Vec::new();
    let mut first: Vec<usize> = Vec::new();
    for (i, p) in cloud.points.iter().enumerate() {
        // 21 bits per axis: unique within ±1e6 voxels of the origin.
        let c = |v: f64| (floor_to_i64(v * inv) & 0x1f_ffff) as u64;
        let key = c(p.x) | (c(p.y) << 21) | (c(p.z) << 42);
        let k = *slot.entry(key).or_insert_with(|| {
            sum_p.push(Vector3::zeros());
            sum_n.push(Vector3::zeros());
            count.push(0);
            first.push(i);
            count.len() - 1
        });
        sum_p[k] += p.coords;
        count[k] += 1;
        if let Some(n) = &cloud.normals {
            sum_n[k] += n[i];
        }
    }
    let points = sum_p.iter().zip(&count).map(|(s, &c)| Point3::from(s / c as f64)).collect();
    let normals = cloud
        .normals
        .as_ref()
        .map(|_| sum_n.iter().map(|s| s.try_normalize(1e-12).unwrap_or_else(Vector3::z)).collect());
    let labels = cloud.labels.as_ref().map(|l| first.iter().map(|&i| l[i]).collect());
    Ok(PointCloud { points, normals, labels, viewpoint: cloud.viewpoint })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_to_i64_is_floor_then_cast_everywhere() {
        let mut xs =
            vec![0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 2.999, -2.999, 1e15 + 0.5, -1e15 - 0.5, 9.3e18, -9.3e18];
        xs.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MIN_POSITIVE, -f64::MIN_POSITIVE]);
        xs.extend([4503599627370497.0, -4503599627370497.0, 0.9999999999999999, -0.9999999999999999]);
        xs.extend((0..2000).map(|i| (i as f64 - 1000.0) * 0.0137));
        for x in xs {
            assert_eq!(floor_to_i64(x), x.floor() as i64, "{x}");
        }
    }
}
