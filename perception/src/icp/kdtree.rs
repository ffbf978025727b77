//! A static 3-d tree for ICP correspondences: exact nearest neighbour *within a gate*.
//!
//! ICP only wants a source point's nearest target point when it lies within the correspondence gate, so the
//! search starts with the gate as its best distance: a point with nothing within the gate costs one descent
//! and a few plane tests, and backtracking never leaves the gate's ball. (kiddo's unbounded `nearest_one`
//! measured 1.6-2.5 µs per query on ICP workloads here, 18x its descent-only query; this tree answers the
//! same exact queries in a fraction of that.)
//!
//! Layout: the points are permuted so that every subtree is a contiguous range; a node covering `[a, b)` splits
//! at `m = a + (b - a) / 2` on the axis of largest extent, with the left range's coordinates <= the split value
//! <= the right range's. Nodes are stored in heap order (children `2k + 1`, `2k + 2`), so the tree needs only
//! one split value and axis per node and no pointers.

/// Points per leaf (scanned linearly).
const LEAF: usize = 8;

#[derive(Clone, Copy, Debug, Default)]
struct Node {
    split: f64,
    axis: u8,
}

/// The tree. Indices returned are positions in the slice it was built from.
#[derive(Clone, Debug)]
pub(crate) struct KdTree3 {
    /// Points in tree order.
    pts: Vec<[f64; 3]>,
    /// Original index of each point in tree order.
    ids: Vec<u32>,
    nodes: Vec<Node>,
}

impl KdTree3 {
    /// Builds the tree over `points` (finite coordinates; at most u32::MAX points).
    pub(crate) fn new(points: &[[f64; 3]]) -> Self {
        let mut order: Vec<u32> = (0..points.len() as u32).collect();
        let mut nodes = Vec::new();
        build(points, &mut order, 0, &mut nodes);
        let pts = order.iter().map(|&i| points[i as usize]).collect();
        Self { pts, ids: order, nodes }
    }

    /// Index of and squared distance to the nearest point whose squared distance is at most `max_d2`, or `None`.
    /// Ties go to the point met first in tree order (deterministic).
    #[inline]
    pub(crate) fn nearest_within(&self, q: &[f64; 3], max_d2: f64) -> Option<(usize, f64)> {
        self.nearest_from(q, (usize::MAX, max_d2))
    }

    /// As [`KdTree3::nearest_within`], starting from a known point: `start` = (its index, its squared distance
    /// to `q`, which must be at most the gate). A close start (e.g. last ICP iteration's correspondence) bounds
    /// the search to a small ball. The result is the same nearest distance.
    #[inline]
    pub(crate) fn nearest_from(&self, q: &[f64; 3], start: (usize, f64)) -> Option<(usize, f64)> {
        let mut best = start;
        self.search(0, 0, self.pts.len(), q, &mut best);
        (best.0 != usize::MAX).then_some(best)
    }

    /// Descent to the query's leaf only (no backtracking): a near, not always the nearest, point within
    /// `max_d2`.
    #[inline]
    pub(crate) fn nearest_approx_within(&self, q: &[f64; 3], max_d2: f64) -> Option<(usize, f64)> {
        let (mut k, mut a, mut b) = (0usize, 0usize, self.pts.len());
        while b - a > LEAF {
            let node = self.nodes[k];
            let m = a + (b - a) / 2;
            if q[node.axis as usize] < node.split {
                b = m;
                k = 2 * k + 1;
            } else {
                a = m;
                k = 2 * k + 2;
            }
        }
        let mut best = (usize::MAX, max_d2);
        self.scan(a, b, q, &mut best);
        (best.0 != usize::MAX).then_some(best)
    }

    #[inline(always)]
    fn scan(&self, a: usize, b: usize, q: &[f64; 3], best: &mut (usize, f64)) {
        for (k, p) in self.pts[a..b].iter().enumerate() {
            let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
            let d = dx * dx + dy * dy + dz * dz;
            if d < best.1 || (d == best.1 && best.0 == usize::MAX) {
                *best = (self.ids[a + k] as usize, d);
            }
        }
    }

    fn search(&self, k: usize, a: usize, b: usize, q: &[f64; 3], best: &mut (usize, f64)) {
        if b - a <= LEAF {
            self.scan(a, b, q, best);
            return;
        }
        let node = self.nodes[k];
        let m = a + (b - a) / 2;
        let diff = q[node.axis as usize] - node.split;
        if diff < 0.0 {
            self.search(2 * k + 1, a, m, q, best);
            if diff * diff <= best.1 {
                self.search(2 * k + 2, m, b, q, best);
            }
        } else {
            self.search(2 * k + 2, m, b, q, best);
            if diff * diff <= best.1 {
                self.search(2 * k + 1, a, m, q, best);
            }
        }
    }
}

fn build(points: &[[f64; 3]], order: &mut [u32], k: usize, nodes: &mut Vec<Node>) {
    if order.len() <= LEAF {
        return;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for &i in order.iter() {
        let p = &points[i as usize];
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let mut axis = 0;
    for a in 1..3 {
        if hi[a] - lo[a] > hi[axis] - lo[axis] {
            axis = a;
        }
    }
    let m = order.len() / 2;
    order.select_nth_unstable_by(m, |&x, &y| points[x as usize][axis].total_cmp(&points[y as usize][axis]));
    let split = points[order[m] as usize][axis];
    if nodes.len() <= k {
        nodes.resize(k + 1, Node::default());
    }
    nodes[k] = Node { split, axis: axis as u8 };
    let (left, right) = order.split_at_mut(m);
    build(points, left, 2 * k + 1, nodes);
    build(points, right, 2 * k + 2, nodes);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(p: &[[f64; 3]], q: &[f64; 3], max_d2: f64) -> Option<f64> {
        p.iter()
            .map(|a| (a[0] - q[0]).powi(2) + (a[1] - q[1]).powi(2) + (a[2] - q[2]).powi(2))
            .filter(|&d| d <= max_d2)
            .min_by(f64::total_cmp)
    }

    #[test]
    fn gated_queries_match_brute_force_on_clustered_planar_and_duplicate_points() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // A noisy sphere shell, a plane (one axis constant) and exact duplicates.
        let mut pts: Vec<[f64; 3]> = (0..3000)
            .map(|_| {
                let (u, v): (f64, f64) =
                    (rng.random::<f64>() * std::f64::consts::TAU, rng.random::<f64>() * std::f64::consts::PI);
                let r = 0.1 + 0.001 * rng.random::<f64>();
                [r * v.sin() * u.cos(), r * v.sin() * u.sin(), r * v.cos()]
            })
            .collect();
        pts.extend((0..1000).map(|i| [0.3, (i % 40) as f64 * 0.002, (i / 40) as f64 * 0.002]));
        pts.extend_from_within(0..500);
        let tree = KdTree3::new(&pts);
        for _ in 0..3000 {
            let q = [
                rng.random::<f64>() * 0.5 - 0.15,
                rng.random::<f64>() * 0.3 - 0.15,
                rng.random::<f64>() * 0.3 - 0.15,
            ];
            for max_d2 in [1e-4, 4e-4, f64::INFINITY] {
                let got = tree.nearest_within(&q, max_d2);
                let want = brute(&pts, &q, max_d2);
                assert_eq!(got.map(|g| g.1), want, "query {q:?} gate {max_d2}");
                if let Some((i, d)) = got {
                    let p = pts[i];
                    let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                    assert_eq!(d2, d);
                }
                if let Some((j, d)) = tree.nearest_approx_within(&q, max_d2) {
                    assert!(d >= want.unwrap_or(f64::INFINITY) && d <= max_d2);
                    // Started from that (approximate) point, the search still finds the nearest.
                    assert_eq!(tree.nearest_from(&q, (j, d)).map(|g| g.1), want);
                }
            }
        }
    }
}
