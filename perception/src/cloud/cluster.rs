//! Euclidean clusters of a crop by voxel connectivity, and the "main part" filter that drops far-away patches a
//! segmentation mislabelled as the object before registration sees them.
//!
//! A label crop from a CNN carries stray patches: a corner of clutter called "bottle" in a few frames, an
//! edge smear. Robust ICP weights discount stray points near the object, but a patch half a metre away moves
//! the crop's centroid (the initial translation of every candidate) and can win the selection when the real
//! object is small in the crop. Connected components of occupied voxels split such patches off in O(N).

use nalgebra::{Point3, Vector3};

use super::voxel::{floor_to_i64, VoxelMap};
use super::PointCloud;

/// Connected components of the occupied voxels of side `cell_m` (26-neighbourhood): points closer than
/// `cell_m` always share a cluster, points farther apart than `2·√3·cell_m` with nothing between them never do.
/// Returns the point indices of each cluster, largest first (ties: lowest first index first). Non-finite
/// points are left out of every cluster. A `cell_m` that is not positive and finite gives no clusters.
pub fn euclidean_clusters(cloud: &PointCloud, cell_m: f64) -> Vec<Vec<usize>> {
    if !(cell_m.is_finite() && cell_m > 0.0) {
        return Vec::new();
    }
    let key = |p: &Point3<f64>| -> Option<[i64; 3]> {
        let k = [p.x / cell_m, p.y / cell_m, p.z / cell_m];
        // |x| < 1e15 exactly when |floor(x)| < 1e15 but for x in (-1e15 - 1, -1e15), where floor reaches -1e15.
        k.iter().all(|c| c.is_finite() && c.abs() < 1e15 && *c >= -1e15 + 1.0).then(|| k.map(floor_to_i64))
    };
    // Occupied cells, numbered in order of first appearance (deterministic).
    let mut cell_of_point: Vec<Option<usize>> = Vec::with_capacity(cloud.len());
    // A fast hasher: SipHash on the cell keys was most of the crop stage on the fused map (27k points).
    let mut cells: VoxelMap<[i64; 3], usize> = VoxelMap::default();
    let mut cell_keys: Vec<[i64; 3]> = Vec::new();
    for p in &cloud.points {
        let id = key(p).map(|k| {
            *cells.entry(k).or_insert_with(|| {
                cell_keys.push(k);
                cell_keys.len() - 1
            })
        });
        cell_of_point.push(id);
    }
    // Union-find over cells.
    let mut parent: Vec<usize> = (0..cell_keys.len()).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (i, k) in cell_keys.iter().enumerate() {
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(&j) = cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                        if a != b {
                            parent[a.max(b)] = a.min(b);
                        }
                    }
                }
            }
        }
    }
    let mut cluster_of_root: VoxelMap<usize, usize> = VoxelMap::default();
    let mut clusters: Vec<Vec<usize>> = Vec::new();
    for (i, c) in cell_of_point.iter().enumerate() {
        let Some(c) = *c else { continue };
        let root = find(&mut parent, c);
        let k = *cluster_of_root.entry(root).or_insert_with(|| {
            clusters.push(Vec::new());
            clusters.len() - 1
        });
        clusters[k].push(i);
    }
    // Stable sort: equal sizes keep first-appearance order.
    clusters.sort_by_key(|c| std::cmp::Reverse(c.len()));
    clusters
}

/// How [`main_part`] decides what belongs to the object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MainPartParams {
    /// Voxel side for connectivity, metres. Default 0.015 (splits patches more than ~5 cm apart).
    pub cell_m: f64,
    /// The object's bounding radius (from its model, not from any truth), metres: clusters with a point within
    /// this distance of the largest cluster's centroid are kept too (an object split by an occluder is still
    /// one object).
    pub object_radius_m: f64,
}

/// The main part of an object's crop: its largest Euclidean cluster, plus every other cluster that has a point
/// within `object_radius_m` of the largest cluster's centroid. Normals, labels and the viewpoint travel along;
/// point order is kept. An empty crop stays empty.
pub fn main_part(cloud: &PointCloud, params: &MainPartParams) -> PointCloud {
    let clusters = euclidean_clusters(cloud, params.cell_m);
    let Some(largest) = clusters.first() else {
        return PointCloud { viewpoint: cloud.viewpoint, ..Default::default() };
    };
    let sum = largest.iter().fold(Vector3::zeros(), |acc, &i| acc + cloud.points[i].coords);
    let centre = Point3::from(sum / largest.len() as f64);
    let r2 = params.object_radius_m * params.object_radius_m;
    let mut keep: Vec<usize> = clusters
        .iter()
        .enumerate()
        .filter(|(k, c)| *k == 0 || c.iter().any(|&i| (cloud.points[i] - centre).norm_squared() <= r2))
        .flat_map(|(_, c)| c.iter().copied())
        .collect();
    keep.sort_unstable();
    cloud.select(&keep)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blob(centre: Point3<f64>, n: usize, spread: f64) -> Vec<Point3<f64>> {
        // A deterministic lattice blob, `spread` metres across.
        let side = (n as f64).cbrt().ceil() as usize;
        (0..n)
            .map(|i| {
                let (x, y, z) = (i % side, (i / side) % side, i / (side * side));
                let s = spread / side as f64;
                centre + Vector3::new(x as f64 * s, y as f64 * s, z as f64 * s)
            })
            .collect()
    }

    #[test]
    fn separate_blobs_are_separate_clusters_largest_first() {
        let mut pts = blob(Point3::new(0.0, 0.0, 1.0), 200, 0.05);
        pts.extend(blob(Point3::new(0.5, 0.0, 1.0), 500, 0.05));
        pts.extend(blob(Point3::new(0.0, 0.5, 1.0), 50, 0.02));
        let cloud = PointCloud::from_points(pts);
        let clusters = euclidean_clusters(&cloud, 0.01);
        let sizes: Vec<usize> = clusters.iter().map(Vec::len).collect();
        assert_eq!(sizes, vec![500, 200, 50]);
        assert!(clusters[0].iter().all(|&i| (200..700).contains(&i)));
    }

    #[test]
    fn main_part_drops_far_patches_and_keeps_near_split_pieces() {
        // The object in two pieces 6 cm apart (an occluder between), a stray patch 60 cm away.
        let mut pts = blob(Point3::new(0.0, 0.0, 1.0), 400, 0.05);
        pts.extend(blob(Point3::new(0.11, 0.0, 1.0), 150, 0.03));
        pts.extend(blob(Point3::new(0.6, 0.0, 1.0), 300, 0.05));
        let labels = vec![7u8; pts.len()];
        let cloud = PointCloud { labels: Some(labels), ..PointCloud::from_points(pts) };
        let p = MainPartParams { cell_m: 0.015, object_radius_m: 0.15 };
        let main = main_part(&cloud, &p);
        assert_eq!(main.len(), 550);
        assert!(main.points.iter().all(|q| q.x < 0.2));
        assert_eq!(main.labels.as_ref().map(Vec::len), Some(550));
        // With a small object radius the split piece goes too.
        let tight = main_part(&cloud, &MainPartParams { object_radius_m: 0.03, ..p });
        assert_eq!(tight.len(), 400);
    }

    #[test]
    fn empty_non_finite_and_bad_cells_do_not_panic() {
        let empty = PointCloud::default();
        assert!(euclidean_clusters(&empty, 0.01).is_empty());
        let p = MainPartParams { cell_m: 0.01, object_radius_m: 0.1 };
        assert!(main_part(&empty, &p).is_empty());
        let cloud =
            PointCloud::from_points(vec![Point3::new(f64::NAN, 0.0, 1.0), Point3::new(0.0, 0.0, 1.0)]);
        assert_eq!(euclidean_clusters(&cloud, 0.01), vec![vec![1]]);
        assert!(euclidean_clusters(&cloud, 0.0).is_empty());
        assert!(euclidean_clusters(&cloud, f64::NAN).is_empty());
    }
}
