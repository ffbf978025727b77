//! Distance constraints handed to the differential-IK QP: one row `ḋ = g·v` per close pair.

/// A reusable buffer of distance rows for an `n`-joint chain: distance `d` (m) and gradient `g = ∂d/∂q`
/// (m/rad, 1 x n), so that `ḋ = g·v`.
#[derive(Clone, Debug, Default)]
pub struct DistanceRows {
    n: usize,
    distances: Vec<f64>,
    gradients: Vec<f64>,
}

impl DistanceRows {
    /// An empty buffer for `n` joints.
    pub fn new(n: usize) -> DistanceRows {
        DistanceRows { n, distances: Vec::with_capacity(32), gradients: Vec::with_capacity(32 * n) }
    }

    /// Number of joints per gradient.
    pub fn dof(&self) -> usize {
        self.n
    }

    /// Removes all rows (keeps the allocation).
    pub fn clear(&mut self) {
        self.distances.clear();
        self.gradients.clear();
    }

    /// Adds a row.
    ///
    /// # Panics
    /// If `gradient.len() != n`.
    pub fn push(&mut self, distance: f64, gradient: &[f64]) {
        assert_eq!(gradient.len(), self.n, "distance gradient length");
        self.distances.push(distance);
        self.gradients.extend_from_slice(gradient);
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.distances.len()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.distances.is_empty()
    }

    /// Distance of row `i` (m).
    pub fn distance(&self, i: usize) -> f64 {
        self.distances[i]
    }

    /// Gradient of row `i` (m/rad).
    pub fn gradient(&self, i: usize) -> &[f64] {
        &self.gradients[i * self.n..(i + 1) * self.n]
    }
}
