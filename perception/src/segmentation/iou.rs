//! Intersection over union of label images.

use image::GrayImage;

/// Pixel counts `[truth][predicted]` over label ids `0..n`; ids outside are ignored.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Confusion {
    /// Number of classes.
    pub n: usize,
    /// Row-major `n x n` counts, row = truth, column = prediction.
    pub counts: Vec<u64>,
}

impl Confusion {
    /// An empty matrix for `n` classes.
    pub fn new(n: usize) -> Self {
        Self { n, counts: vec![0; n * n] }
    }

    /// Adds one image pair (same size, else an error message naming both sizes).
    pub fn add(&mut self, predicted: &GrayImage, truth: &GrayImage) -> Result<(), String> {
        if predicted.dimensions() != truth.dimensions() {
            return Err(format!(
                "prediction is {:?} but truth is {:?}",
                predicted.dimensions(),
                truth.dimensions()
            ));
        }
        for (p, t) in predicted.as_raw().iter().zip(truth.as_raw()) {
            let (p, t) = (*p as usize, *t as usize);
            if p < self.n && t < self.n {
                self.counts[t * self.n + p] += 1;
            }
        }
        Ok(())
    }

    /// Per-class IoU = TP / (TP + FP + FN); `None` for a class in neither truth nor prediction.
    pub fn iou(&self) -> Vec<Option<f64>> {
        (0..self.n)
            .map(|c| {
                let tp = self.counts[c * self.n + c];
                let row: u64 = (0..self.n).map(|j| self.counts[c * self.n + j]).sum();
                let col: u64 = (0..self.n).map(|i| self.counts[i * self.n + c]).sum();
                let union = row + col - tp;
                (union > 0).then(|| tp as f64 / union as f64)
            })
            .collect()
    }

    /// Mean IoU over `classes` that are defined.
    pub fn mean_iou(&self, classes: &[usize]) -> Option<f64> {
        let iou = self.iou();
        let v: Vec<f64> = classes.iter().filter_map(|&c| iou.get(c).copied().flatten()).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iou_of_a_known_pair() {
        let truth = GrayImage::from_raw(4, 1, vec![1, 1, 0, 0]).unwrap();
        let pred = GrayImage::from_raw(4, 1, vec![1, 0, 0, 2]).unwrap();
        let mut c = Confusion::new(3);
        c.add(&pred, &truth).unwrap();
        let iou = c.iou();
        assert_eq!(iou[1], Some(0.5)); // tp 1, union 2
        assert_eq!(iou[0], Some(1.0 / 3.0)); // tp 1 (pixel 2), truth {2,3}, pred {1,2}: union 3
        assert_eq!(iou[2], Some(0.0));
        assert!(c.add(&GrayImage::new(2, 2), &truth).is_err());
    }
}
