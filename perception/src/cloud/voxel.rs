//! Voxel-grid down-sampling.

use super::{CloudError, PointCloud};
use nalgebra::{Point3, Vector3};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A multiply-rotate hasher for voxel keys (the default SipHash costs more than the rest of the pass).
#[derive(Default)]
struct VoxelHasher(u64);

impl Hasher for VoxelHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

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
    let mut slot: HashMap<u64, usize, BuildHasherDefault<VoxelHasher>> =
        HashMap::with_capacity_and_hasher(cloud.len() / 4, Default::default());
    let mut sum_p: Vec<Vector3<f64>> = Vec::new();
    let mut sum_n: Vec<Vector3<f64>> = Vec::new();
    let mut count: Vec<u32> = Vec::new();
    let mut first: Vec<usize> = Vec::new();
    for (i, p) in cloud.points.iter().enumerate() {
        // 21 bits per axis: unique within ±1e6 voxels of the origin.
        let c = |v: f64| ((v * inv).floor() as i64 & 0x1f_ffff) as u64;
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
