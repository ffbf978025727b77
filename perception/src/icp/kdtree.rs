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
//! one split value and axis per node and no pointers. Each node also keeps its split cell, so that a query can
//! start at a hinted leaf (last ICP iteration's answer) and climb only as far as the ball of its best distance
//! leaves the cell ([`KdTree3::nearest_hinted`]), and the tight bounding box of its points: descents enter a
//! subtree only when its box is closer than the best distance. On surface samples a box is much thinner than
//! the split cell along the surface normal, so a query off the surface prunes far more with it. A box is
//! inside its node's split cell, so the pruning is never weaker than the cell's and the answers are the same
//! (with 16-point scan leaves, ICP on the bench's 20k crop and 150k clouds ran 1.15-1.3x faster than with the
//! incremental split-cell distance and 8-point leaves, registrations interleaved in one process). The tree is
//! still split down to 8 points ([`SPLIT_LEAF`]), so its order, approximate and k-nearest answers are
//! unchanged; exact searches scan subtrees of up to [`LEAF`].

/// Points per leaf of the exact searches (scanned linearly): a subtree of at most this many points is scanned
/// whole. With box pruning, 16 ran ICP on the bench clouds 1.1-1.3x faster than 8 (the boxes alone gained a few
/// per cent); 32 was no faster than 16.
const LEAF: usize = 16;

/// Points per leaf of the build, the approximate descent and the k-nearest search: subtrees are split down to
/// this size, so tree order, approximate answers and k-nearest sets are those of the 8-point-leaf tree these
/// searches were tuned with (SegICP's coarse stages and the normals use them), while exact nearest-neighbour
/// searches stop at [`LEAF`].
const SPLIT_LEAF: usize = 8;

#[derive(Clone, Copy, Debug, Default)]
struct Node {
    split: f64,
    axis: u8,
}

/// The tree. Indices returned are positions in the slice it was built from.
#[derive(Clone, Debug)]
pub(crate) struct KdTree3 {
    /// Coordinates in tree order, one array per axis (leaf scans read them as contiguous runs).
    xs: Vec<f64>,
    ys: Vec<f64>,
    zs: Vec<f64>,
    /// Original index of each point in tree order.
    ids: Vec<u32>,
    nodes: Vec<Node>,
    /// Every node's tight bounding box of its points (lower x, y, z, upper x, y, z), in heap order, leaves
    /// included (empty nodes: an inverted box, never entered).
    boxes: Vec<[f64; 6]>,
    /// Every node's range of tree positions and split cell (the region its splits bound; unbounded sides
    /// infinite), in heap order, leaves included.
    cells: Vec<Cell>,
    /// The leaf (heap index) holding each tree position.
    leaf_of: Vec<u32>,
}

/// A node's tree positions `a..b` and split cell `lo..hi`.
#[derive(Clone, Copy, Debug)]
struct Cell {
    a: u32,
    b: u32,
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Default for Cell {
    fn default() -> Self {
        Self { a: 0, b: 0, lo: [f64::NEG_INFINITY; 3], hi: [f64::INFINITY; 3] }
    }
}

impl KdTree3 {
    /// Builds the tree over `points` (finite coordinates; at most u32::MAX points).
    pub(crate) fn new(points: &[[f64; 3]]) -> Self {
        Self::build_from(points, true)
    }

    /// [`KdTree3::new`], the two subtrees under the root built in parallel or not (the same tree either way).
    fn build_from(points: &[[f64; 3]], parallel: bool) -> Self {
        // The points travel with their indices while the tree is built: the median selections compare
        // coordinates next to each other instead of through the index (1.5-2x faster builds).
        let mut items: Vec<([f64; 3], u32)> =
            points.iter().enumerate().map(|(i, p)| (*p, i as u32)).collect();
        let mut heap = Heap::default();
        let root = Cell { b: points.len() as u32, ..Cell::default() };
        if parallel {
            build_split_in_two(&mut items, root, &mut heap);
        } else {
            build(&mut items, 0, root, &mut heap);
        }
        let order: Vec<u32> = items.iter().map(|&(_, i)| i).collect();
        let Heap { nodes, cells, boxes } = heap;
        let mut leaf_of = vec![0u32; points.len()];
        // The scan leaf of a position: the first node on its path with at most LEAF points.
        for (k, c) in cells.iter().enumerate() {
            let parent_splits = k == 0 || {
                let p = &cells[(k - 1) / 2];
                p.b - p.a > LEAF as u32
            };
            if c.b - c.a <= LEAF as u32 && (k == 0 || c.b > c.a) && parent_splits {
                for slot in &mut leaf_of[c.a as usize..c.b as usize] {
                    *slot = k as u32;
                }
            }
        }
        let axis = |a: usize| items.iter().map(|(p, _)| p[a]).collect::<Vec<f64>>();
        Self { xs: axis(0), ys: axis(1), zs: axis(2), ids: order, nodes, boxes, cells, leaf_of }
    }

    /// The original index of every tree position: a spatially coherent order of the points (each subtree is a
    /// contiguous run), good for visiting them as queries.
    pub(crate) fn order(&self) -> &[u32] {
        &self.ids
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
        if self.ids.is_empty() {
            return (start.0 != usize::MAX).then_some(start);
        }
        // Leaves accept strictly closer points only; a point exactly at the gate still counts when nothing was
        // found yet, so the bound starts just above the gate then.
        let (mut bi, mut bd) = match start.0 {
            usize::MAX => (u32::MAX, start.1.next_up()),
            _ => (u32::MAX - 1, start.1),
        };
        // Subtrees whose box is not closer than the best distance are never entered.
        if self.box_d2(0, q) < bd {
            self.search(0, 0, self.ids.len(), q, &mut bi, &mut bd);
        }
        match bi {
            u32::MAX => None,
            i if i == u32::MAX - 1 => Some(start),
            i => Some((self.ids[i as usize] as usize, bd)),
        }
    }

    /// Exact nearest point within `sqrt(max_d2)`, searched bottom-up from the leaf of tree position `*hint`
    /// (from an earlier call for a nearby query, e.g. the same source point in the last ICP iteration; any
    /// value `>= len` starts from the query's own leaf). Scans that leaf, then climbs: at each level it stops
    /// once the ball of the best distance lies inside the node's split cell (no point outside can be closer),
    /// else it searches the sibling subtree. With a good hint most queries end after one leaf scan. `*hint` is
    /// set to the tree position found (`u32::MAX`: none). Same distance as [`KdTree3::nearest_within`].
    #[inline]
    pub(crate) fn nearest_hinted(&self, q: &[f64; 3], max_d2: f64, hint: &mut u32) -> Option<(usize, f64)> {
        let n = self.ids.len();
        if n == 0 {
            *hint = u32::MAX;
            return None;
        }
        let mut node = match self.leaf_of.get(*hint as usize) {
            Some(&leaf) => leaf as usize,
            None => self.leaf_of_query(q),
        };
        let (mut bi, mut bd) = (u32::MAX, max_d2.next_up());
        let c = self.cells[node];
        self.scan(c.a as usize, c.b as usize, q, &mut bi, &mut bd);
        while node != 0 && !ball_inside(q, bd, &self.cells[node]) {
            let sib = if node % 2 == 1 { node + 1 } else { node - 1 };
            if self.box_d2(sib, q) < bd {
                let s = &self.cells[sib];
                self.search(sib, s.a as usize, s.b as usize, q, &mut bi, &mut bd);
            }
            node = (node - 1) / 2;
        }
        *hint = bi;
        (bi != u32::MAX).then(|| (self.ids[bi as usize] as usize, bd))
    }

    /// The coordinates of tree position `at` (the point `order()[at]`).
    #[inline(always)]
    pub(crate) fn point(&self, at: usize) -> [f64; 3] {
        [self.xs[at], self.ys[at], self.zs[at]]
    }

    /// Heap index of the (scan) leaf whose cell holds `q`.
    #[inline]
    fn leaf_of_query(&self, q: &[f64; 3]) -> usize {
        self.descend(q, LEAF).0
    }

    /// Descent to the node of at most `leaf` points whose cell holds `q`: its heap index and its range `a..b`
    /// of tree positions.
    #[inline]
    fn descend(&self, q: &[f64; 3], leaf: usize) -> (usize, usize, usize) {
        let (mut k, mut a, mut b) = (0usize, 0usize, self.ids.len());
        while b - a > leaf {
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
        (k, a, b)
    }

    /// Descent to the query's leaf only (no backtracking): a near, not always the nearest, point within
    /// `max_d2`.
    #[inline]
    pub(crate) fn nearest_approx_within(&self, q: &[f64; 3], max_d2: f64) -> Option<(usize, f64)> {
        if self.ids.is_empty() {
            return None;
        }
        let (_, a, b) = self.descend(q, SPLIT_LEAF);
        let (mut bi, mut bd) = (u32::MAX, max_d2.next_up());
        self.scan(a, b, q, &mut bi, &mut bd);
        (bi != u32::MAX).then(|| (self.ids[bi as usize] as usize, bd))
    }

    /// The closest point of tree positions `a..b` if strictly closer than `bd`: updates `bi` (tree position)
    /// and `bd`. The first of equally close points wins.
    #[inline(always)]
    fn scan(&self, a: usize, b: usize, q: &[f64; 3], bi: &mut u32, bd: &mut f64) {
        let (xs, ys, zs) = (&self.xs[a..b], &self.ys[a..b], &self.zs[a..b]);
        let (mut best_i, mut best_d) = (usize::MAX, *bd);
        for i in 0..xs.len() {
            let (dx, dy, dz) = (xs[i] - q[0], ys[i] - q[1], zs[i] - q[2]);
            let d = dx * dx + dy * dy + dz * dz;
            if d < best_d {
                best_d = d;
                best_i = i;
            }
        }
        if best_i != usize::MAX {
            *bd = best_d;
            *bi = (a + best_i) as u32;
        }
    }

    /// Squared distance from `q` to node `k`'s box (0 inside it).
    #[inline(always)]
    fn box_d2(&self, k: usize, q: &[f64; 3]) -> f64 {
        let b = &self.boxes[k];
        let dx = (b[0] - q[0]).max(q[0] - b[3]).max(0.0);
        let dy = (b[1] - q[1]).max(q[1] - b[4]).max(0.0);
        let dz = (b[2] - q[2]).max(q[2] - b[5]).max(0.0);
        dx * dx + dy * dy + dz * dz
    }

    /// Searches node `k` (tree positions `a..b`) for points strictly closer than `bd`: the child on `q`'s side
    /// of the split first, each child only when its box is closer than the best distance so far.
    fn search(&self, k: usize, a: usize, b: usize, q: &[f64; 3], bi: &mut u32, bd: &mut f64) {
        if b - a <= LEAF {
            self.scan(a, b, q, bi, bd);
            return;
        }
        let node = self.nodes[k];
        let m = a + (b - a) / 2;
        let ((nk, na, nb), (fk, fa, fb)) = if q[node.axis as usize] < node.split {
            ((2 * k + 1, a, m), (2 * k + 2, m, b))
        } else {
            ((2 * k + 2, m, b), (2 * k + 1, a, m))
        };
        if self.box_d2(nk, q) < *bd {
            self.search(nk, na, nb, q, bi, bd);
        }
        if self.box_d2(fk, q) < *bd {
            self.search(fk, fa, fb, q, bi, bd);
        }
    }

    /// The up to `k` nearest points within `sqrt(max_d2)` of `q`, as (squared distance, index) sorted by
    /// distance, written to `out` (cleared first). Exact; ties broken by tree order.
    pub(crate) fn k_nearest_within(&self, q: &[f64; 3], k: usize, max_d2: f64, out: &mut Vec<(f64, u32)>) {
        out.clear();
        if k == 0 {
            return;
        }
        self.search_k(0, 0, self.ids.len(), q, k, max_d2, out);
    }

    /// The current k-th distance bound: the gate until `out` holds `k` points.
    #[inline(always)]
    fn bound(out: &[(f64, u32)], k: usize, max_d2: f64) -> f64 {
        if out.len() < k {
            max_d2
        } else {
            out[k - 1].0
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn search_k(
        &self,
        node: usize,
        a: usize,
        b: usize,
        q: &[f64; 3],
        k: usize,
        max_d2: f64,
        out: &mut Vec<(f64, u32)>,
    ) {
        if b - a <= SPLIT_LEAF {
            for i in 0..b - a {
                let (dx, dy, dz) = (self.xs[a + i] - q[0], self.ys[a + i] - q[1], self.zs[a + i] - q[2]);
                let d = dx * dx + dy * dy + dz * dz;
                if d <= Self::bound(out, k, max_d2) && (out.len() < k || d < out[k - 1].0) {
                    // Sorted insert into a list of at most k (k is small: tens).
                    let at = out.partition_point(|e| e.0 <= d);
                    if out.len() == k {
                        out.pop();
                    }
                    out.insert(at, (d, self.ids[a + i]));
                }
            }
            return;
        }
        let n = self.nodes[node];
        let m = a + (b - a) / 2;
        let diff = q[n.axis as usize] - n.split;
        let (near, far) = if diff < 0.0 {
            ((2 * node + 1, a, m), (2 * node + 2, m, b))
        } else {
            ((2 * node + 2, m, b), (2 * node + 1, a, m))
        };
        // A child is entered only when its box is within the bound (it may hold a point that is kept).
        if self.box_d2(near.0, q) <= Self::bound(out, k, max_d2) {
            self.search_k(near.0, near.1, near.2, q, k, max_d2, out);
        }
        let bound = Self::bound(out, k, max_d2);
        if diff * diff <= bound && self.box_d2(far.0, q) <= bound {
            self.search_k(far.0, far.1, far.2, q, k, max_d2, out);
        }
    }
}

/// True when the ball of squared radius `d2` about `q` lies inside `c`'s split cell.
#[inline(always)]
fn ball_inside(q: &[f64; 3], d2: f64, c: &Cell) -> bool {
    (0..3).all(|a| {
        let (l, h) = (q[a] - c.lo[a], c.hi[a] - q[a]);
        l >= 0.0 && h >= 0.0 && l * l >= d2 && h * h >= d2
    })
}

/// Below this many points the tree is built on one thread.
const PAR_BUILD_MIN: usize = 8192;

/// The per-node arrays of a tree under construction, in heap order (node `k`'s children are `2k + 1`, `2k + 2`).
#[derive(Default)]
struct Heap {
    nodes: Vec<Node>,
    cells: Vec<Cell>,
    boxes: Vec<[f64; 6]>,
}

impl Heap {
    /// Grows the arrays to hold node `k` (new entries: no split, an unbounded cell, an inverted box).
    fn ensure(&mut self, k: usize) {
        if self.cells.len() <= k {
            self.cells.resize(k + 1, Cell::default());
            let inverted = [
                f64::INFINITY,
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ];
            self.boxes.resize(k + 1, inverted);
        }
    }
}

/// [`build`] from the root, the two subtrees under it built in parallel (each into its own heap, then placed
/// into the whole tree's): the same tree as the sequential build.
fn build_split_in_two(items: &mut [([f64; 3], u32)], root: Cell, heap: &mut Heap) {
    if items.len() < PAR_BUILD_MIN {
        build(items, 0, root, heap);
        return;
    }
    let Some((m, left, right)) = split_node(items, 0, root, heap) else { return };
    let (l, r) = items.split_at_mut(m);
    let sub = |items: &mut [([f64; 3], u32)], cell: Cell| {
        let mut h = Heap::default();
        build(items, 0, cell, &mut h);
        h
    };
    let (hl, hr) = rayon::join(|| sub(l, left), || sub(r, right));
    // Local heap index j of the subtree rooted at global index g (1 or 2): level ⌊log2(j + 1)⌋, offset
    // j + 1 - 2^level, global (g + 1) · 2^level - 1 + offset.
    let place = |j: usize, g: usize| {
        let level = (usize::BITS - 1 - (j + 1).leading_zeros()) as usize;
        ((g + 1) << level) - 1 + (j + 1 - (1 << level))
    };
    for (g, sub) in [(1usize, hl), (2usize, hr)] {
        for (j, (c, b)) in sub.cells.into_iter().zip(sub.boxes).enumerate() {
            let k = place(j, g);
            heap.ensure(k);
            heap.cells[k] = c;
            heap.boxes[k] = b;
        }
        for (j, n) in sub.nodes.into_iter().enumerate() {
            let k = place(j, g);
            if heap.nodes.len() <= k {
                heap.nodes.resize(k + 1, Node::default());
            }
            heap.nodes[k] = n;
        }
    }
}

/// Records node `k` (its cell and its points' box) and, when it holds more than a build leaf, splits it at the
/// median of its longest box side: the split position in `items` and the children's cells.
fn split_node(
    items: &mut [([f64; 3], u32)],
    k: usize,
    cell: Cell,
    heap: &mut Heap,
) -> Option<(usize, Cell, Cell)> {
    heap.ensure(k);
    heap.cells[k] = cell;
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for (p, _) in items.iter() {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    heap.boxes[k] = [lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]];
    if items.len() <= SPLIT_LEAF {
        return None;
    }
    let mut axis = 0;
    for a in 1..3 {
        if hi[a] - lo[a] > hi[axis] - lo[axis] {
            axis = a;
        }
    }
    let m = items.len() / 2;
    items.select_nth_unstable_by(m, |x, y| x.0[axis].total_cmp(&y.0[axis]));
    let split = items[m].0[axis];
    if heap.nodes.len() <= k {
        heap.nodes.resize(k + 1, Node::default());
    }
    heap.nodes[k] = Node { split, axis: axis as u8 };
    let mid = cell.a + m as u32;
    let mut left = Cell { b: mid, ..cell };
    left.hi[axis] = split;
    let mut right = Cell { a: mid, ..cell };
    right.lo[axis] = split;
    Some((m, left, right))
}

/// Builds node `k` over `items` (tree positions `cell.a..cell.b`) and everything below it.
fn build(items: &mut [([f64; 3], u32)], k: usize, cell: Cell, heap: &mut Heap) {
    if let Some((m, left, right)) = split_node(items, k, cell, heap) {
        let (l, r) = items.split_at_mut(m);
        build(l, 2 * k + 1, left, heap);
        build(r, 2 * k + 2, right, heap);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Squared distance (m²), the brute-force reference the tree's answers must equal exactly.
    fn d2(a: &[f64; 3], q: &[f64; 3]) -> f64 {
        (a[0] - q[0]).powi(2) + (a[1] - q[1]).powi(2) + (a[2] - q[2]).powi(2)
    }

    fn brute(p: &[[f64; 3]], q: &[f64; 3], max_d2: f64) -> Option<f64> {
        p.iter().map(|a| d2(a, q)).filter(|&d| d <= max_d2).min_by(f64::total_cmp)
    }

    #[test]
    fn the_parallel_build_gives_the_sequential_tree() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut pts: Vec<[f64; 3]> = (0..30_001)
            .map(|_| [rng.random::<f64>(), rng.random::<f64>() * 0.3, rng.random::<f64>() * 0.1])
            .collect();
        pts.extend_from_within(0..500);
        let (a, b) = (KdTree3::build_from(&pts, true), KdTree3::build_from(&pts, false));
        assert_eq!(a.ids, b.ids);
        assert_eq!((a.xs.clone(), a.ys.clone(), a.zs.clone()), (b.xs.clone(), b.ys.clone(), b.zs.clone()));
        assert_eq!(a.boxes, b.boxes);
        assert_eq!(a.leaf_of, b.leaf_of);
        assert_eq!(a.nodes.len(), b.nodes.len());
        for (x, y) in a.nodes.iter().zip(&b.nodes) {
            assert_eq!((x.split.to_bits(), x.axis), (y.split.to_bits(), y.axis));
        }
        assert_eq!(a.cells.len(), b.cells.len());
        for (x, y) in a.cells.iter().zip(&b.cells) {
            assert_eq!((x.a, x.b, x.lo, x.hi), (y.a, y.b, y.lo, y.hi));
        }
    }

    #[test]
    fn k_nearest_within_matches_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut pts: Vec<[f64; 3]> = (0..4000)
            .map(|_| [rng.random::<f64>() * 0.2, rng.random::<f64>() * 0.2, rng.random::<f64>() * 0.02])
            .collect();
        pts.extend_from_within(0..300);
        let tree = KdTree3::new(&pts);
        let mut out = Vec::new();
        for _ in 0..500 {
            let q = [rng.random::<f64>() * 0.2, rng.random::<f64>() * 0.2, rng.random::<f64>() * 0.02];
            for (k, r) in [(1usize, 0.01f64), (30, 0.01), (30, 0.003), (7, f64::INFINITY)] {
                tree.k_nearest_within(&q, k, r * r, &mut out);
                let mut want: Vec<f64> = pts.iter().map(|a| d2(a, &q)).filter(|&d| d <= r * r).collect();
                want.sort_by(f64::total_cmp);
                want.truncate(k);
                assert_eq!(out.iter().map(|e| e.0).collect::<Vec<_>>(), want, "k {k} r {r}");
                for &(d, i) in &out {
                    let p = pts[i as usize];
                    assert_eq!(d2(&p, &q), d);
                }
            }
        }
    }

    #[test]
    fn hinted_bottom_up_queries_match_brute_force_from_any_hint() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut pts: Vec<[f64; 3]> = (0..5000)
            .map(|_| {
                let (u, v): (f64, f64) =
                    (rng.random::<f64>() * std::f64::consts::TAU, rng.random::<f64>() * std::f64::consts::PI);
                [0.1 * v.sin() * u.cos(), 0.1 * v.sin() * u.sin(), 0.1 * v.cos()]
            })
            .collect();
        pts.extend((0..900).map(|i| [0.25, (i % 30) as f64 * 0.002, (i / 30) as f64 * 0.002]));
        pts.extend_from_within(0..400);
        let tree = KdTree3::new(&pts);
        for trial in 0..4000 {
            let q = [
                rng.random::<f64>() * 0.4 - 0.13,
                rng.random::<f64>() * 0.26 - 0.13,
                rng.random::<f64>() * 0.26 - 0.13,
            ];
            let max_d2 = [1e-4, 4e-4, 1e-6, f64::INFINITY][trial % 4];
            let want = brute(&pts, &q, max_d2);
            // No hint, a random hint, and the answer's own position as the hint.
            let mut hints = vec![u32::MAX, rng.random_range(0..pts.len() as u32)];
            let mut h = u32::MAX;
            tree.nearest_hinted(&q, max_d2, &mut h);
            hints.push(h);
            for mut h in hints {
                let got = tree.nearest_hinted(&q, max_d2, &mut h);
                assert_eq!(got.map(|g| g.1), want, "query {q:?} gate {max_d2}");
                if let Some((i, d)) = got {
                    let p = pts[i];
                    assert_eq!(d2(&p, &q), d);
                    assert_eq!(tree.ids[h as usize] as usize, i);
                } else {
                    assert_eq!(h, u32::MAX);
                }
            }
        }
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
                    assert_eq!(d2(&p, &q), d);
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
