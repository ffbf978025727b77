//! Statistical outlier removal (mean distance to the k nearest neighbours).

use super::{CloudError, PointCloud};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::num::NonZeroUsize;

/// Parameters of [`remove_statistical_outliers`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutlierParams {
    /// Neighbours per point (not counting the point itself). Default 12.
    pub neighbours: usize,
    /// A point is an outlier when its mean neighbour distance exceeds the cloud's mean by this many standard
    /// deviations. Default 2.0.
    pub std_ratio: f64,
}

impl Default for OutlierParams {
    fn default() -> Self {
        Self { neighbours: 12, std_ratio: 2.0 }
    }
}

/// Drops points whose mean distance to their `neighbours` nearest neighbours is more than `std_ratio` standard
/// deviations above the mean over the cloud (flying pixels at depth edges, stray mislabelled points). Returns the
/// kept cloud and the indices kept (ascending).
pub fn remove_statistical_outliers(
    cloud: &PointCloud,
    params: &OutlierParams,
) -> Result<(PointCloud, Vec<usize>), CloudError> {
    let k = NonZeroUsize::new(params.neighbours + 1).filter(|_| params.neighbours > 0).ok_or(
        CloudError::InvalidParameter {
            name: "neighbours",
            value: params.neighbours as f64,
            why: "must be >= 1",
        },
    )?;
    if cloud.len() <= params.neighbours {
        let all: Vec<usize> = (0..cloud.len()).collect();
        return Ok((cloud.clone(), all));
    }
    cloud.validate()?;
    let pts = cloud.as_arrays();
    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&pts).map_err(|_| {
        CloudError::InvalidParameter { name: "points", value: pts.len() as f64, why: "kd-tree build failed" }
    })?;
    let mean_d: Vec<f64> = pts
        .par_iter()
        .map(|q| {
            let nn = tree.query(q).nearest_n::<SquaredEuclidean<f64>>(k).execute();
            let s: f64 = nn.iter().skip(1).map(|r| r.distance.sqrt()).sum();
            s / (nn.len().max(2) - 1) as f64
        })
        .collect();
    let n = mean_d.len() as f64;
    let mu = mean_d.iter().sum::<f64>() / n;
    let sigma = (mean_d.iter().map(|d| (d - mu) * (d - mu)).sum::<f64>() / n).sqrt();
    let limit = mu + params.std_ratio * sigma;
    let keep: Vec<usize> = (0..mean_d.len()).filter(|&i| mean_d[i] <= limit).collect();
    Ok((cloud.select(&keep), keep))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::voxel_downsample;
    use nalgebra::Point3;

    #[test]
    fn isolated_points_are_removed_and_a_dense_grid_is_kept() {
        let mut points: Vec<Point3<f64>> = (0..40)
            .flat_map(|i| (0..40).map(move |j| Point3::new(i as f64 * 0.002, j as f64 * 0.002, 1.0)))
            .collect();
        points.push(Point3::new(0.04, 0.04, 1.2));
        points.push(Point3::new(-0.1, 0.0, 0.9));
        let cloud = PointCloud::from_points(points);
        let (kept, idx) = remove_statistical_outliers(&cloud, &OutlierParams::default()).unwrap();
        assert!(!idx.contains(&1600) && !idx.contains(&1601));
        assert!(kept.len() >= 1550, "{}", kept.len());
        // Voxel of 4 mm merges 2x2 blocks of the 2 mm grid.
        let v = voxel_downsample(&kept, 0.004).unwrap();
        assert!((380..=460).contains(&v.len()), "{}", v.len());
    }
}
