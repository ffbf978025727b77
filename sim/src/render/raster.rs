//! Triangle setup, binning into tiles and the parallel z-buffer pass.
//!
//! Coverage is decided in f64 with edge functions evaluated in a canonical endpoint order: two triangles that
//! share an edge evaluate it bit-for-bit identically (up to sign), so with the tie rule below every sample on
//! a shared edge goes to exactly one of them and meshes render without cracks or double coverage. Depth is
//! tested on 1/z, which is affine in ideal pixel coordinates; the z-buffer holds f32 1/z (about 1e-7
//! relative, far below any depth that matters here). The buffer stores the index of the winning setup;
//! setups are ordered by primitive, and equal depths go to the lower index, so the result does not depend on
//! thread scheduling.

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use super::fastmath::round_i64;
use super::layout::{SampleLayout, TILE};

/// Setup index of "no triangle".
pub(crate) const NONE: u32 = u32::MAX;

/// Triangles whose bounding box is at least this many cells wide classify whole tile rows first.
const WIDE_CELLS: usize = 16;

/// A triangle ready to rasterise, in ideal pinhole pixel space.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TriSetup {
    /// Index of the item the triangle belongs to.
    pub item: u32,
    /// Canonical edge start points and deltas, and the sign that makes "inside" positive.
    ax: [f64; 3],
    ay: [f64; 3],
    dx: [f64; 3],
    dy: [f64; 3],
    s: [f64; 3],
    /// 1/z = pa·u + pb·v + pc, from the unclipped triangle's plane (exact along every pixel ray).
    pub pa: f64,
    pub pb: f64,
    pub pc: f64,
    /// Unit normal in the camera frame, turned towards the camera.
    pub normal_camera: [f32; 3],
    /// Inclusive cell bounds relative to the grid origin, already clamped to the grid.
    cx0: usize,
    cx1: usize,
    cy0: usize,
    cy1: usize,
}

impl TriSetup {
    /// Edge function `i` at (u, v), signed so that inside is positive.
    #[inline(always)]
    fn edge(&self, i: usize, u: f64, v: f64) -> f64 {
        (self.dx[i] * (v - self.ay[i]) - self.dy[i] * (u - self.ax[i])) * self.s[i]
    }

    #[inline(always)]
    fn covers(&self, u: f64, v: f64) -> bool {
        for i in 0..3 {
            let e = self.edge(i, u, v);
            // e == 0 only on the edge line: it belongs to the side whose sign is +1.
            if !(e > 0.0 || (e == 0.0 && self.s[i] > 0.0)) {
                return false;
            }
        }
        true
    }

    /// Classifies a box of samples: `Some(true)` all strictly inside (with a margin far above rounding),
    /// `Some(false)` all outside one edge, `None` mixed.
    #[inline]
    fn classify_box(&self, b: &[f64; 4]) -> Option<bool> {
        let mut all_in = true;
        for i in 0..3 {
            let c = [
                self.edge(i, b[0], b[1]),
                self.edge(i, b[2], b[1]),
                self.edge(i, b[0], b[3]),
                self.edge(i, b[2], b[3]),
            ];
            let lo = c.iter().copied().fold(f64::MAX, f64::min);
            let hi = c.iter().copied().fold(f64::MIN, f64::max);
            let margin = 1e-9 * (self.dx[i].abs() + self.dy[i].abs()) * (1.0 + b[2].abs() + b[3].abs());
            if hi < -margin {
                return Some(false);
            }
            if lo <= margin {
                all_in = false;
            }
        }
        if all_in {
            Some(true)
        } else {
            None
        }
    }
}

/// Camera-frame triangles of every item, set up against a layout.
pub(crate) struct SetupInput<'a> {
    /// Camera-frame vertices of each item.
    pub verts_camera: &'a [Vec<Point3<f64>>],
    /// Ideal pinhole pixel coordinates of each camera-frame vertex (meaningful where z >= near).
    pub verts_pixel: &'a [Vec<[f64; 2]>],
    /// Triangles of each item.
    pub triangles: Vec<&'a [[u32; 3]]>,
    /// Whether back faces of each item may be skipped (closed, outward-wound meshes).
    pub cull_back: Vec<bool>,
    pub near_m: f64,
}

/// Ideal pinhole pixel coordinates of camera-frame points (the projection used by the setup).
pub(crate) fn project_vertices(verts: &[Point3<f64>], layout: &SampleLayout) -> Vec<[f64; 2]> {
    let k = &layout.camera.intrinsics;
    verts.iter().map(|q| [k.fx * q.x / q.z + k.cx, k.fy * q.y / q.z + k.cy]).collect()
}

/// Sets up every triangle in parallel: back-face culling, near-plane clipping, projection, grid culling.
/// The result is ordered by (item, triangle).
pub(crate) fn setup_triangles(input: &SetupInput<'_>, layout: &SampleLayout) -> Vec<TriSetup> {
    const CHUNK: usize = 2048;
    let jobs: Vec<(usize, usize)> = input
        .triangles
        .iter()
        .enumerate()
        .flat_map(|(item, tris)| (0..tris.len().div_ceil(CHUNK)).map(move |c| (item, c * CHUNK)))
        .collect();
    let chunks: Vec<Vec<TriSetup>> = jobs
        .par_iter()
        .map(|&(item, first)| {
            let tris = input.triangles[item];
            let verts = &input.verts_camera[item];
            let px = &input.verts_pixel[item];
            let end = (first + CHUNK).min(tris.len());
            let mut out = Vec::with_capacity(end - first);
            for t in &tris[first..end] {
                let i = [t[0] as usize, t[1] as usize, t[2] as usize];
                let p = [verts[i[0]], verts[i[1]], verts[i[2]]];
                let q = [px[i[0]], px[i[1]], px[i[2]]];
                setup_one(item as u32, p, q, input.cull_back[item], input.near_m, layout, &mut out);
            }
            out
        })
        .collect();
    let mut all = Vec::with_capacity(chunks.iter().map(Vec::len).sum());
    for c in chunks {
        all.extend(c);
    }
    all
}

/// Lexicographic order of two points, used to evaluate shared edges identically from both sides.
#[inline]
fn lex_less(a: &[f64; 2], b: &[f64; 2]) -> bool {
    a[0] < b[0] || (a[0] == b[0] && a[1] < b[1])
}

fn setup_one(
    item: u32,
    p: [Point3<f64>; 3],
    q: [[f64; 2]; 3],
    cull_back: bool,
    near: f64,
    layout: &SampleLayout,
    out: &mut Vec<TriSetup>,
) {
    let inside = [p[0].z >= near, p[1].z >= near, p[2].z >= near];
    if !(inside[0] || inside[1] || inside[2]) {
        return;
    }
    // Plane of the unclipped triangle in the camera frame: n·x = d. The camera (origin) is on the side the
    // normal points to when d < 0.
    let n: Vector3<f64> = (p[1] - p[0]).cross(&(p[2] - p[0]));
    let d = n.dot(&p[0].coords);
    if d == 0.0 || !d.is_finite() || (cull_back && d > 0.0) {
        return; // seen edge-on, or a back face of a closed mesh
    }
    let k = &layout.camera.intrinsics;
    let plane = [n.x / (k.fx * d), n.y / (k.fy * d), (n.z - n.x * k.cx / k.fx - n.y * k.cy / k.fy) / d];
    let facing = n * (-d.signum() / n.norm());
    let normal = [facing.x as f32, facing.y as f32, facing.z as f32];
    let proj = |q: &Point3<f64>| [k.fx * q.x / q.z + k.cx, k.fy * q.y / q.z + k.cy];
    let meta = (item, plane, normal);
    if inside[0] && inside[1] && inside[2] {
        emit(meta, q, layout, out);
        return;
    }
    // Sutherland-Hodgman against z = near; the crossing point is computed from the endpoints in a fixed
    // order so that neighbours sharing the edge get the same point.
    let mut poly: Vec<Point3<f64>> = Vec::with_capacity(4);
    for i in 0..3 {
        let (a, b) = (p[i], p[(i + 1) % 3]);
        let (ia, ib) = (inside[i], inside[(i + 1) % 3]);
        if ia {
            poly.push(a);
        }
        if ia != ib {
            let (lo, hi) = if lex_less(&[a.x, a.y], &[b.x, b.y]) || (a.x == b.x && a.y == b.y && a.z < b.z) {
                (a, b)
            } else {
                (b, a)
            };
            let t = (near - lo.z) / (hi.z - lo.z);
            let mut q = lo + (hi - lo) * t;
            q.z = near;
            poly.push(q);
        }
    }
    let s: Vec<[f64; 2]> = poly.iter().map(proj).collect();
    for i in 1..s.len() - 1 {
        emit(meta, [s[0], s[i], s[i + 1]], layout, out);
    }
}

fn emit(meta: (u32, [f64; 3], [f32; 3]), v: [[f64; 2]; 3], layout: &SampleLayout, out: &mut Vec<TriSetup>) {
    let area2 = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1]) - (v[1][1] - v[0][1]) * (v[2][0] - v[0][0]);
    if area2 == 0.0 || !area2.is_finite() {
        return;
    }
    let minu = v[0][0].min(v[1][0]).min(v[2][0]);
    let maxu = v[0][0].max(v[1][0]).max(v[2][0]);
    let minv = v[0][1].min(v[1][1]).min(v[2][1]);
    let maxv = v[0][1].max(v[1][1]).max(v[2][1]);
    // Cells whose samples can lie inside the bounding box (sample u in [c - 0.5, c + 0.5)).
    let gx0 = layout.cell_x0 as f64;
    let gy0 = layout.cell_y0 as f64;
    // Far-off vertices are clamped first so that the integer conversion cannot overflow.
    let cell = |x: f64| round_i64(x.clamp(-1e9, 1e9)) as f64;
    let cx0 = (cell(minu) - gx0).max(0.0);
    let cx1 = (cell(maxu) - gx0).min(layout.cells_w as f64 - 1.0);
    let cy0 = (cell(minv) - gy0).max(0.0);
    let cy1 = (cell(maxv) - gy0).min(layout.cells_h as f64 - 1.0);
    if !(cx0 <= cx1 && cy0 <= cy1) {
        return;
    }
    let orient = area2.signum();
    let (item, plane, normal_camera) = meta;
    let mut t = TriSetup {
        item,
        ax: [0.0; 3],
        ay: [0.0; 3],
        dx: [0.0; 3],
        dy: [0.0; 3],
        s: [0.0; 3],
        pa: plane[0],
        pb: plane[1],
        pc: plane[2],
        normal_camera,
        cx0: cx0 as usize,
        cx1: cx1 as usize,
        cy0: cy0 as usize,
        cy1: cy1 as usize,
    };
    for i in 0..3 {
        let (a, b) = (v[i], v[(i + 1) % 3]);
        let (lo, hi, sign) = if lex_less(&a, &b) { (a, b, 1.0) } else { (b, a, -1.0) };
        // cross(b - a, p - a) is positive inside a positively oriented triangle; evaluated from the
        // canonical endpoints it flips with `sign`, and with the orientation for clockwise triangles.
        t.ax[i] = lo[0];
        t.ay[i] = lo[1];
        t.dx[i] = hi[0] - lo[0];
        t.dy[i] = hi[1] - lo[1];
        t.s[i] = sign * orient;
    }
    out.push(t);
}

/// Sorts triangle setups into the tiles their cell bounds touch (in setup order, which keeps ties stable).
fn bin_triangles(setups: &[TriSetup], layout: &SampleLayout) -> Vec<Vec<u32>> {
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); layout.num_tiles()];
    for (i, t) in setups.iter().enumerate() {
        for ty in t.cy0 / TILE..=t.cy1 / TILE {
            for tx in t.cx0 / TILE..=t.cx1 / TILE {
                bins[ty * layout.tiles_x + tx].push(i as u32);
            }
        }
    }
    bins
}

/// The z-buffer pass: for every sample (in sample order) the winning setup index ([`NONE`] for nothing).
pub(crate) fn rasterise(setups: &[TriSetup], layout: &SampleLayout, far_m: f64) -> Vec<u32> {
    let bins = bin_triangles(setups, layout);
    let n = layout.sample_uv.len();
    let mut inv_z = vec![0.0f32; n];
    let mut winner = vec![NONE; n];
    // Hand each tile its own contiguous slices of the sample buffers.
    let mut work: Vec<(usize, &mut [f32], &mut [u32])> = Vec::with_capacity(layout.num_tiles());
    let (mut zr, mut wr) = (&mut inv_z[..], &mut winner[..]);
    for t in 0..layout.num_tiles() {
        let len = layout.tile_samples(t).len();
        let (z0, z1) = zr.split_at_mut(len);
        let (w0, w1) = wr.split_at_mut(len);
        work.push((t, z0, w0));
        zr = z1;
        wr = w1;
    }
    let min_inv_z = 1.0 / far_m;
    work.into_par_iter().for_each(|(tile, zbuf, wbuf)| {
        let bin = &bins[tile];
        if bin.is_empty() || zbuf.is_empty() {
            return;
        }
        let s0 = layout.tile_samples(tile).start;
        let (tx, ty) = (tile % layout.tiles_x, tile / layout.tiles_x);
        let (tcx0, tcy0) = (tx * TILE, ty * TILE);
        let slot0 = tile * TILE * TILE;
        for &si in bin {
            let t = &setups[si as usize];
            let (x0, x1) = (t.cx0.max(tcx0) - tcx0, t.cx1.min(tcx0 + TILE - 1) - tcx0);
            let (y0, y1) = (t.cy0.max(tcy0) - tcy0, t.cy1.min(tcy0 + TILE - 1) - tcy0);
            let wide = x1 - x0 + 1 >= WIDE_CELLS;
            for ly in y0..=y1 {
                let row = slot0 + ly * TILE;
                let first = layout.cell_start[row + x0] as usize;
                let last = layout.cell_start[row + x1 + 1] as usize;
                if first == last {
                    continue;
                }
                // Wide triangles: accept or reject the whole row span when its sample box allows.
                let class = if wide {
                    let rb = &layout.row_bounds[tile * TILE + ly];
                    if x0 == 0 && x1 == TILE - 1 {
                        t.classify_box(rb)
                    } else {
                        let mut b = [f64::MAX, rb[1], f64::MIN, rb[3]];
                        for s in [first, last - 1] {
                            b[0] = b[0].min(layout.sample_uv[s][0]);
                            b[2] = b[2].max(layout.sample_uv[s][0]);
                        }
                        // Only exact for pinhole rows (samples sorted by u); otherwise test per sample.
                        if layout.camera.distortion.is_zero() {
                            t.classify_box(&b)
                        } else {
                            None
                        }
                    }
                } else {
                    None
                };
                match class {
                    Some(false) => continue,
                    Some(true) => {
                        for s in first..last {
                            let [u, v] = layout.sample_uv[s];
                            depth_test(t, si, u, v, min_inv_z, &mut zbuf[s - s0], &mut wbuf[s - s0]);
                        }
                    }
                    None => {
                        for s in first..last {
                            let [u, v] = layout.sample_uv[s];
                            if t.covers(u, v) {
                                depth_test(t, si, u, v, min_inv_z, &mut zbuf[s - s0], &mut wbuf[s - s0]);
                            }
                        }
                    }
                }
            }
        }
    });
    winner
}

#[inline(always)]
fn depth_test(t: &TriSetup, si: u32, u: f64, v: f64, min_inv_z: f64, z: &mut f32, w: &mut u32) {
    let iz = t.pa * u + t.pb * v + t.pc;
    if iz < min_inv_z {
        return;
    }
    let iz = iz as f32;
    if iz > *z || (iz == *z && si < *w) {
        *z = iz;
        *w = si;
    }
}
