//! Triangle setup, binning into tiles and the parallel z-buffer pass.
//!
//! Coverage is decided in f64 with edge functions evaluated in a canonical endpoint order: two triangles that
//! share an edge evaluate it bit-for-bit identically (up to sign), so with the tie rule below every sample on
//! a shared edge goes to exactly one of them and meshes render without cracks or double coverage. Depth is
//! tested on 1/z, which is affine in ideal pixel coordinates; the z-buffer holds f32 1/z (about 1e-7
//! relative, far below any depth that matters here). Equal depths go to the lower primitive id, so the result
//! does not depend on thread scheduling.

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use super::layout::{SampleLayout, TILE};

/// Primitive id of "no triangle".
pub(crate) const NO_PRIM: u32 = u32::MAX;

/// A triangle ready to rasterise, in ideal pinhole pixel space.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TriSetup {
    /// Global primitive id (index over all items' triangles).
    prim: u32,
    /// Canonical edge start points and deltas, and the sign that makes "inside" positive.
    ax: [f64; 3],
    ay: [f64; 3],
    dx: [f64; 3],
    dy: [f64; 3],
    s: [f64; 3],
    /// 1/z = pa·u + pb·v + pc.
    pa: f64,
    pb: f64,
    pc: f64,
    /// Inclusive cell bounds relative to the grid origin, already clamped to the grid.
    cx0: usize,
    cx1: usize,
    cy0: usize,
    cy1: usize,
}

impl TriSetup {
    #[inline(always)]
    fn covers(&self, u: f64, v: f64) -> bool {
        for i in 0..3 {
            let e = (self.dx[i] * (v - self.ay[i]) - self.dy[i] * (u - self.ax[i])) * self.s[i];
            // e == 0 only on the edge line: it belongs to the side whose sign is +1.
            if !(e > 0.0 || (e == 0.0 && self.s[i] > 0.0)) {
                return false;
            }
        }
        true
    }
}

/// Camera-frame triangles of every item plus their primitive ids, set up against `layout`.
pub(crate) struct SetupInput<'a> {
    /// Camera-frame vertices of each item.
    pub verts_camera: &'a [Vec<Point3<f64>>],
    /// Triangles of each item.
    pub triangles: Vec<&'a [[u32; 3]]>,
    /// First primitive id of each item (`items + 1` entries).
    pub prim_offsets: &'a [u32],
    pub near_m: f64,
}

/// Sets up every triangle in parallel: near-plane clipping, projection, culling against the grid.
pub(crate) fn setup_triangles(input: &SetupInput<'_>, layout: &SampleLayout) -> Vec<TriSetup> {
    let n_items = input.triangles.len();
    let chunks: Vec<Vec<TriSetup>> = (0..n_items)
        .into_par_iter()
        .flat_map_iter(|item| {
            let tris = input.triangles[item];
            let verts = &input.verts_camera[item];
            let base = input.prim_offsets[item];
            // Split big meshes into chunks so both cores share the work of one large object.
            tris.chunks(4096)
                .enumerate()
                .map(move |(ci, chunk)| (item, verts, base + (ci * 4096) as u32, chunk))
        })
        .map(|(_, verts, base, chunk)| {
            let mut out = Vec::with_capacity(chunk.len());
            for (k, t) in chunk.iter().enumerate() {
                let p = [verts[t[0] as usize], verts[t[1] as usize], verts[t[2] as usize]];
                setup_one(base + k as u32, p, input.near_m, layout, &mut out);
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

fn setup_one(prim: u32, p: [Point3<f64>; 3], near: f64, layout: &SampleLayout, out: &mut Vec<TriSetup>) {
    let inside = [p[0].z >= near, p[1].z >= near, p[2].z >= near];
    if !inside.iter().any(|&b| b) {
        return;
    }
    // Plane of the unclipped triangle in the camera frame: n·x = d.
    let n: Vector3<f64> = (p[1] - p[0]).cross(&(p[2] - p[0]));
    let d = n.dot(&p[0].coords);
    if d == 0.0 || !d.is_finite() {
        return; // the plane passes through the camera centre: seen edge-on
    }
    let k = &layout.camera.intrinsics;
    let plane = [n.x / (k.fx * d), n.y / (k.fy * d), (n.z - n.x * k.cx / k.fx - n.y * k.cy / k.fy) / d];
    let proj = |q: &Point3<f64>| [k.fx * q.x / q.z + k.cx, k.fy * q.y / q.z + k.cy];
    if inside.iter().all(|&b| b) {
        emit(prim, [proj(&p[0]), proj(&p[1]), proj(&p[2])], plane, layout, out);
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
        emit(prim, [s[0], s[i], s[i + 1]], plane, layout, out);
    }
}

fn emit(prim: u32, v: [[f64; 2]; 3], plane: [f64; 3], layout: &SampleLayout, out: &mut Vec<TriSetup>) {
    let area2 = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1]) - (v[1][1] - v[0][1]) * (v[2][0] - v[0][0]);
    if area2 == 0.0 || !area2.is_finite() {
        return;
    }
    let (mut minu, mut maxu, mut minv, mut maxv) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for q in &v {
        minu = minu.min(q[0]);
        maxu = maxu.max(q[0]);
        minv = minv.min(q[1]);
        maxv = maxv.max(q[1]);
    }
    // Cells whose samples can lie inside the bounding box (sample u in [c - 0.5, c + 0.5)).
    let gx0 = layout.cell_x0 as f64;
    let gy0 = layout.cell_y0 as f64;
    let cx0 = ((minu + 0.5).floor() - gx0).max(0.0);
    let cx1 = ((maxu + 0.5).floor() - gx0).min(layout.cells_w as f64 - 1.0);
    let cy0 = ((minv + 0.5).floor() - gy0).max(0.0);
    let cy1 = ((maxv + 0.5).floor() - gy0).min(layout.cells_h as f64 - 1.0);
    if !(cx0 <= cx1 && cy0 <= cy1) {
        return;
    }
    let orient = area2.signum();
    let mut t = TriSetup {
        prim,
        ax: [0.0; 3],
        ay: [0.0; 3],
        dx: [0.0; 3],
        dy: [0.0; 3],
        s: [0.0; 3],
        pa: plane[0],
        pb: plane[1],
        pc: plane[2],
        cx0: cx0 as usize,
        cx1: cx1 as usize,
        cy0: cy0 as usize,
        cy1: cy1 as usize,
    };
    for i in 0..3 {
        let (a, b) = (v[i], v[(i + 1) % 3]);
        let (lo, hi, sign) = if lex_less(&a, &b) { (a, b, 1.0) } else { (b, a, -1.0) };
        // Edge function of (a -> b) is positive inside a positively oriented triangle; in canonical order
        // it is multiplied by `sign`, and by the orientation for clockwise triangles.
        t.ax[i] = lo[0];
        t.ay[i] = lo[1];
        t.dx[i] = hi[0] - lo[0];
        t.dy[i] = hi[1] - lo[1];
        t.s[i] = sign * orient;
    }
    out.push(t);
}

/// Sorts triangle setups into the tiles their cell bounds touch.
pub(crate) fn bin_triangles(setups: &[TriSetup], layout: &SampleLayout) -> Vec<Vec<u32>> {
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

/// The z-buffer pass: for every sample (in sample order) the nearest primitive and its 1/z (0 = nothing).
pub(crate) fn rasterise(setups: &[TriSetup], layout: &SampleLayout, far_m: f64) -> (Vec<f32>, Vec<u32>) {
    let bins = bin_triangles(setups, layout);
    let n = layout.sample_uv.len();
    let mut inv_z = vec![0.0f32; n];
    let mut prim = vec![NO_PRIM; n];
    // Hand each tile its own contiguous slices of the sample buffers.
    let mut work: Vec<(usize, &mut [f32], &mut [u32])> = Vec::with_capacity(layout.num_tiles());
    let (mut zr, mut pr) = (&mut inv_z[..], &mut prim[..]);
    for t in 0..layout.num_tiles() {
        let len = layout.tile_samples(t).len();
        let (z0, z1) = zr.split_at_mut(len);
        let (p0, p1) = pr.split_at_mut(len);
        work.push((t, z0, p0));
        zr = z1;
        pr = p1;
    }
    let min_inv_z = 1.0 / far_m;
    work.into_par_iter().for_each(|(tile, zbuf, pbuf)| {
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
            for ly in y0..=y1 {
                let row = slot0 + ly * TILE;
                let first = layout.cell_start[row + x0] as usize;
                let last = layout.cell_start[row + x1 + 1] as usize;
                // Cells of one tile row are consecutive slots, so their samples form one range.
                for s in first..last {
                    let [u, v] = layout.sample_uv[s];
                    if !t.covers(u, v) {
                        continue;
                    }
                    let iz = t.pa * u + t.pb * v + t.pc;
                    if iz < min_inv_z {
                        continue;
                    }
                    let iz = iz as f32;
                    let l = s - s0;
                    if iz > zbuf[l] || (iz == zbuf[l] && t.prim < pbuf[l]) {
                        zbuf[l] = iz;
                        pbuf[l] = t.prim;
                    }
                }
            }
        }
    });
    (inv_z, prim)
}
