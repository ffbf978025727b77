//! Splitting a labelled cloud into per-label clouds in one pass.

use super::PointCloud;

/// Per-label crops of one cloud, indexed by label id (0..=255).
#[derive(Clone, Debug)]
pub struct LabelCrops {
    crops: Vec<PointCloud>,
}

impl LabelCrops {
    /// The crop of label `id` (empty when no point carries it).
    pub fn get(&self, id: u8) -> &PointCloud {
        &self.crops[id as usize]
    }

    /// Takes the crop of label `id` out, leaving an empty cloud.
    pub fn take(&mut self, id: u8) -> PointCloud {
        std::mem::take(&mut self.crops[id as usize])
    }

    /// Label ids that have at least one point, ascending.
    pub fn labels(&self) -> Vec<u8> {
        (0..=255u8).filter(|&i| !self.crops[i as usize].is_empty()).collect()
    }
}

/// Splits a cloud into one cloud per label in a single O(N) pass (plus a counting pass to size the buffers).
/// A cloud without labels goes entirely to label 0. Normals travel with their points; crops keep the viewpoint.
pub fn split_by_label(cloud: &PointCloud) -> LabelCrops {
    let mut counts = [0usize; 256];
    let labels = cloud.labels.as_deref();
    match labels {
        Some(l) => l.iter().for_each(|&id| counts[id as usize] += 1),
        None => counts[0] = cloud.len(),
    }
    let mut crops: Vec<PointCloud> = counts
        .iter()
        .enumerate()
        .map(|(id, &n)| PointCloud {
            points: Vec::with_capacity(n),
            normals: cloud.normals.as_ref().map(|_| Vec::with_capacity(n)),
            labels: labels.map(|_| vec![id as u8; n]),
            viewpoint: cloud.viewpoint,
        })
        .collect();
    for (i, p) in cloud.points.iter().enumerate() {
        let id = labels.map_or(0, |l| l[i]) as usize;
        crops[id].points.push(*p);
        if let (Some(dst), Some(src)) = (crops[id].normals.as_mut(), cloud.normals.as_ref()) {
            dst.push(src[i]);
        }
    }
    LabelCrops { crops }
}

/// The points of one label (one pass, no other crops built).
pub fn crop_label(cloud: &PointCloud, id: u8) -> PointCloud {
    let Some(labels) = cloud.labels.as_deref() else {
        return if id == 0 {
            cloud.clone()
        } else {
            PointCloud { viewpoint: cloud.viewpoint, ..Default::default() }
        };
    };
    let idx: Vec<usize> = labels.iter().enumerate().filter(|(_, &l)| l == id).map(|(i, _)| i).collect();
    cloud.select(&idx)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn split_puts_every_point_in_its_labels_crop_once() {
        let points: Vec<Point3<f64>> = (0..100).map(|i| Point3::new(i as f64, 0.0, 1.0)).collect();
        let labels: Vec<u8> = (0..100).map(|i| (i % 3) as u8 * 2).collect();
        let cloud = PointCloud { points, labels: Some(labels), ..Default::default() };
        let crops = split_by_label(&cloud);
        assert_eq!(crops.labels(), vec![0, 2, 4]);
        assert_eq!(crops.get(0).len() + crops.get(2).len() + crops.get(4).len(), 100);
        assert!(crops.get(2).points.iter().all(|p| (p.x as usize) % 3 == 1));
        assert_eq!(crop_label(&cloud, 4).points, crops.get(4).points);
        assert!(crops.get(1).is_empty());
    }
}
