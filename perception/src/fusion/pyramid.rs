//! Vertex, normal and image-intensity maps and their 3-level pyramids, for the live frame and for the map's
//! predicted view alike.
//!
//! Invalid vertices have z = 0; invalid normals are zero; invalid intensities are NaN. Every buffer is
//! allocated once, at the camera's size, and rewritten in place each frame.

use rayon::prelude::*;

use super::camera::FusionCamera;
use super::simd::avx2_multiversion;

/// Largest step between neighbouring vertices that still gives a normal, metres (a depth edge otherwise).
const NORMAL_MAX_STEP_M: f32 = 0.05;
/// Pixels of a 2x2 block further than this in depth from the block's first valid pixel are left out of its
/// average, metres (3 σ_r of the bilateral filter).
const DOWNSAMPLE_MAX_DZ_M: f32 = 0.09;

/// The maps of one pyramid level, row-major.
#[derive(Clone, Debug)]
pub struct LevelMaps {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Vertices in the camera frame, metres (z = 0: invalid).
    pub vertex: Vec<[f32; 3]>,
    /// Unit normals in the camera frame, turned towards the camera (zero: invalid).
    pub normal: Vec<[f32; 3]>,
    /// Image intensity (label ids x scale, or grey 0..1), smoothed by a 3x3 binomial kernel; NaN: invalid.
    pub intensity: Vec<f32>,
    /// Intensity gradient (d/du, d/dv) per pixel of this level; NaN: invalid. Filled for the model only.
    pub gradient: Vec<[f32; 2]>,
    /// Per pixel, with the gradients: 1 when the 2x2 block with this pixel at its top-left has all four
    /// intensities and gradients valid and some gradient non-zero, i.e. when a bilinear sample inside the
    /// block can carry image information; 0 otherwise (tracking then skips the sample without reading it).
    pub informative_block: Vec<u8>,
    scratch: Vec<f32>,
    scratch_w: Vec<f32>,
}

impl LevelMaps {
    fn new(width: usize, height: usize) -> Self {
        let n = width * height;
        Self {
            width,
            height,
            vertex: vec![[0.0; 3]; n],
            normal: vec![[0.0; 3]; n],
            intensity: vec![f32::NAN; n],
            gradient: vec![[f32::NAN; 2]; n],
            informative_block: vec![0; n],
            scratch: vec![f32::NAN; n],
            scratch_w: vec![0.0; n],
        }
    }

    /// Number of valid vertices.
    pub fn valid_count(&self) -> usize {
        self.vertex.iter().filter(|v| v[2] > 0.0).count()
    }
}

/// The three levels (0 = full resolution).
#[derive(Clone, Debug)]
pub struct MapPyramid {
    /// Levels, fine to coarse.
    pub levels: Vec<LevelMaps>,
}

impl MapPyramid {
    /// Buffers for `camera`'s size.
    pub fn new(camera: &FusionCamera) -> Self {
        Self { levels: camera.levels.iter().map(|l| LevelMaps::new(l.width, l.height)).collect() }
    }

    /// Fills level 0's vertices from depth (metres, 0 invalid) through the camera's ray table.
    pub fn set_depth(&mut self, camera: &FusionCamera, depth_m: &[f32]) {
        let l0 = &mut self.levels[0];
        let w = l0.width;
        l0.vertex.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
            for (u, out) in row.iter_mut().enumerate() {
                *out = vertex_from_depth(camera, depth_m, v * w + u);
            }
        });
    }

    /// From level 0's vertices and intensities (already set): level-0 normals, then the coarser levels by
    /// 2x2 block averaging (depth-edge aware), each level's intensities smoothed, and, when `gradients`,
    /// the intensity gradients.
    pub fn build(&mut self, with_intensity: bool, gradients: bool) {
        {
            let l0 = &mut self.levels[0];
            compute_normals(&l0.vertex, l0.width, l0.height, &mut l0.normal);
        }
        self.build_from_level0(with_intensity, gradients);
    }

    /// Level-0 normals from level-0 vertices only (the other levels untouched).
    pub fn compute_level0_normals(&mut self) {
        let l0 = &mut self.levels[0];
        compute_normals(&l0.vertex, l0.width, l0.height, &mut l0.normal);
    }

    /// Level-0 normals of the vertices `depth_m` would give through [`MapPyramid::set_depth`], without
    /// writing those vertices (the live frame takes its normals from the filtered depth and its vertices
    /// from the raw depth: one vertex pass instead of two). The same normals as `set_depth` then
    /// [`MapPyramid::compute_level0_normals`].
    pub fn compute_level0_normals_from_depth(&mut self, camera: &FusionCamera, depth_m: &[f32]) {
        let l0 = &mut self.levels[0];
        let (w, h) = (l0.width, l0.height);
        l0.normal
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(v, row)| normals_row_of_depth(camera, depth_m, v, w, h, row));
    }

    /// As [`MapPyramid::build`] but keeping level 0's normals as they are (the predicted view sets them).
    pub fn build_from_level0(&mut self, with_intensity: bool, gradients: bool) {
        for l in 1..self.levels.len() {
            let (fine, coarse) = self.levels.split_at_mut(l);
            downsample(&fine[l - 1], &mut coarse[0], with_intensity);
        }
        if with_intensity {
            for level in &mut self.levels {
                smooth_intensity(level);
                if gradients {
                    compute_gradients(level);
                    mark_informative_blocks(level);
                }
            }
        }
    }
}

/// The camera-frame vertex of level-0 pixel `i` at depth `depth_m[i]` (metres; 0: invalid, the zero vertex).
#[inline(always)]
fn vertex_from_depth(camera: &FusionCamera, depth_m: &[f32], i: usize) -> [f32; 3] {
    let z = depth_m[i];
    if z > 0.0 {
        let r = camera.ray(i);
        [r[0] * z, r[1] * z, z]
    } else {
        [0.0; 3]
    }
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm2(a: [f32; 3]) -> f32 {
    a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
}

/// Normals by central differences: n = (V(u+1) - V(u-1)) x (V(v+1) - V(v-1)), turned to face the camera.
pub fn compute_normals(vertex: &[[f32; 3]], width: usize, height: usize, normal: &mut [[f32; 3]]) {
    normal
        .par_chunks_mut(width)
        .enumerate()
        .for_each(|(v, row)| normals_row_of_vertices(vertex, v, width, height, row));
}

/// Largest squared central-difference step that still gives a normal, metres².
const NORMAL_MAX2: f32 = (2.0 * NORMAL_MAX_STEP_M) * (2.0 * NORMAL_MAX_STEP_M);

avx2_multiversion! {
    /// Row `v` of [`compute_normals`].
    fn normals_row_of_vertices(
        vertex: &[[f32; 3]],
        v: usize,
        width: usize,
        height: usize,
        row: &mut [[f32; 3]],
    ) {
        normals_row(&|i| vertex[i], v, width, height, row)
    }
}

avx2_multiversion! {
    /// Row `v` of [`MapPyramid::compute_level0_normals_from_depth`].
    fn normals_row_of_depth(
        camera: &FusionCamera,
        depth_m: &[f32],
        v: usize,
        width: usize,
        height: usize,
        row: &mut [[f32; 3]],
    ) {
        normals_row(&|i| vertex_from_depth(camera, depth_m, i), v, width, height, row)
    }
}

/// Normals of row `v` by central differences, the vertex of pixel `i` given by `vertex(i)`.
#[inline(always)]
fn normals_row(
    vertex: &impl Fn(usize) -> [f32; 3],
    v: usize,
    width: usize,
    height: usize,
    row: &mut [[f32; 3]],
) {
    for (u, n) in row.iter_mut().enumerate() {
        *n = [0.0; 3];
        if u == 0 || v == 0 || u + 1 >= width || v + 1 >= height {
            continue;
        }
        let i = v * width + u;
        let p = vertex(i);
        if p[2] <= 0.0 {
            continue;
        }
        let (l, r, t, b) = (vertex(i - 1), vertex(i + 1), vertex(i - width), vertex(i + width));
        if l[2] <= 0.0 || r[2] <= 0.0 || t[2] <= 0.0 || b[2] <= 0.0 {
            continue;
        }
        let dx = sub(r, l);
        let dy = sub(b, t);
        if norm2(dx) > NORMAL_MAX2 || norm2(dy) > NORMAL_MAX2 {
            continue;
        }
        let c = [dx[1] * dy[2] - dx[2] * dy[1], dx[2] * dy[0] - dx[0] * dy[2], dx[0] * dy[1] - dx[1] * dy[0]];
        let len = norm2(c).sqrt();
        if len <= 1e-12 {
            continue;
        }
        let s = if c[0] * p[0] + c[1] * p[1] + c[2] * p[2] > 0.0 { -1.0 / len } else { 1.0 / len };
        *n = [c[0] * s, c[1] * s, c[2] * s];
    }
}

fn downsample(fine: &LevelMaps, coarse: &mut LevelMaps, with_intensity: bool) {
    let cw = coarse.width;
    let LevelMaps { vertex, normal, intensity, .. } = coarse;
    vertex
        .par_chunks_mut(cw)
        .zip(normal.par_chunks_mut(cw))
        .zip(intensity.par_chunks_mut(cw))
        .enumerate()
        .for_each(|(v, ((vrow, nrow), irow))| downsample_row(fine, v, vrow, nrow, irow, with_intensity));
}

avx2_multiversion! {
    /// Row `v` of the coarse level of [`downsample`].
    fn downsample_row(
        fine: &LevelMaps,
        v: usize,
        vrow: &mut [[f32; 3]],
        nrow: &mut [[f32; 3]],
        irow: &mut [f32],
        with_intensity: bool,
    ) {
        let (fw, cw) = (fine.width, vrow.len());
        for u in 0..cw {
            let idx = [
                (2 * v) * fw + 2 * u,
                (2 * v) * fw + 2 * u + 1,
                (2 * v + 1) * fw + 2 * u,
                (2 * v + 1) * fw + 2 * u + 1,
            ];
            let reference = idx.iter().map(|&i| fine.vertex[i][2]).find(|&z| z > 0.0);
            let (mut sv, mut sn, mut count, mut ncount) = ([0.0f32; 3], [0.0f32; 3], 0.0f32, 0);
            let (mut si, mut icount) = (0.0f32, 0.0f32);
            if let Some(z0) = reference {
                for &i in &idx {
                    let p = fine.vertex[i];
                    if p[2] <= 0.0 || (p[2] - z0).abs() > DOWNSAMPLE_MAX_DZ_M {
                        continue;
                    }
                    for k in 0..3 {
                        sv[k] += p[k];
                    }
                    count += 1.0;
                    let n = fine.normal[i];
                    if n[2] != 0.0 || n[0] != 0.0 || n[1] != 0.0 {
                        for k in 0..3 {
                            sn[k] += n[k];
                        }
                        ncount += 1;
                    }
                    if with_intensity {
                        let a = fine.intensity[i];
                        if a.is_finite() {
                            si += a;
                            icount += 1.0;
                        }
                    }
                }
            }
            if count > 0.0 {
                vrow[u] = [sv[0] / count, sv[1] / count, sv[2] / count];
            } else {
                vrow[u] = [0.0; 3];
            }
            let len = norm2(sn).sqrt();
            nrow[u] =
                if ncount > 0 && len > 1e-6 { [sn[0] / len, sn[1] / len, sn[2] / len] } else { [0.0; 3] };
            irow[u] = if icount > 0.0 { si / icount } else { f32::NAN };
        }
    }
}

/// Masked value and weight of an intensity: `(x, 1)` when finite, `(0, 0)` when invalid (NaN).
#[inline(always)]
fn masked(x: f32) -> (f32, f32) {
    if x.is_finite() {
        (x, 1.0)
    } else {
        (0.0, 0.0)
    }
}

/// 3x3 binomial smoothing of the intensity (invalid pixels stay invalid and give no weight). The kernel
/// (1 2 1)ᵀ(1 2 1) is separable and so is its validity-masked version: a row pass sums weighted values and
/// weights, a column pass sums those and divides. Both passes run over whole rows with the neighbours as
/// shifted slices (no per-pixel bounds tests), which the compiler turns into vector code.
fn smooth_intensity(level: &mut LevelMaps) {
    let (w, h) = (level.width, level.height);
    let LevelMaps { intensity, scratch, scratch_w, .. } = level;
    // Rows: masked weighted sums of the three horizontal neighbours (outside the image: no weight).
    scratch
        .par_chunks_mut(w)
        .zip(scratch_w.par_chunks_mut(w))
        .enumerate()
        .for_each(|(v, (sa, sw))| smooth_row_pass(&intensity[v * w..(v + 1) * w], sa, sw));
    let (sa, sw) = (&*scratch, &*scratch_w);
    intensity.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
        let at = |q: usize| (&sa[q * w..(q + 1) * w], &sw[q * w..(q + 1) * w]);
        let (c, up, down) = (at(v), (v > 0).then(|| at(v - 1)), (v + 1 < h).then(|| at(v + 1)));
        smooth_column_pass(row, c, up, down)
    });
}

avx2_multiversion! {
    /// The row pass of [`smooth_intensity`] for one row: masked weighted sums of the three horizontal
    /// neighbours into `sa`, their weights into `sw` (outside the image: no weight).
    fn smooth_row_pass(row: &[f32], sa: &mut [f32], sw: &mut [f32]) {
        let w = row.len();
        // (2·centre + left) + right, the order of the per-pixel sums; the ends lack one neighbour.
        let edge = |u: usize, n: Option<usize>| {
            let (x, k) = masked(row[u]);
            let (nx, nk) = n.map_or((0.0, 0.0), |n| masked(row[n]));
            (2.0 * x + nx, 2.0 * k + nk)
        };
        if w == 1 {
            let (x, k) = masked(row[0]);
            (sa[0], sw[0]) = (2.0 * x, 2.0 * k);
            return;
        }
        (sa[0], sw[0]) = edge(0, Some(1));
        (sa[w - 1], sw[w - 1]) = edge(w - 1, Some(w - 2));
        let n = w - 2;
        let (l, c, r) = (&row[..n], &row[1..w - 1], &row[2..]);
        let (oa, ow) = (&mut sa[1..w - 1], &mut sw[1..w - 1]);
        for u in 0..n {
            let ((xl, kl), (xc, kc), (xr, kr)) = (masked(l[u]), masked(c[u]), masked(r[u]));
            oa[u] = 2.0 * xc + xl + xr;
            ow[u] = 2.0 * kc + kl + kr;
        }
    }
}

avx2_multiversion! {
    /// [`column_pass`] for a row with or without rows above and below.
    fn smooth_column_pass(
        row: &mut [f32],
        c: (&[f32], &[f32]),
        up: Option<(&[f32], &[f32])>,
        down: Option<(&[f32], &[f32])>,
    ) {
        match (up, down) {
            (Some(up), Some(down)) => column_pass::<true, true>(row, c, up, down),
            (Some(up), None) => column_pass::<true, false>(row, c, up, c),
            (None, Some(down)) => column_pass::<false, true>(row, c, c, down),
            (None, None) => column_pass::<false, false>(row, c, c, c),
        }
    }
}

/// The column pass of [`smooth_intensity`] for one row: `(2·centre + up + down)` of the row sums, divided
/// by the same sums of the weights, where the row's own pixel is valid; `UP`/`DOWN` say whether the row
/// above/below exists (the per-pixel sums keep that order).
#[inline(always)]
fn column_pass<const UP: bool, const DOWN: bool>(
    row: &mut [f32],
    c: (&[f32], &[f32]),
    up: (&[f32], &[f32]),
    down: (&[f32], &[f32]),
) {
    let w = row.len();
    let (ca, cw, ua, uw, da, dw) = (&c.0[..w], &c.1[..w], &up.0[..w], &up.1[..w], &down.0[..w], &down.1[..w]);
    for u in 0..w {
        let (mut a, mut m) = (2.0 * ca[u], 2.0 * cw[u]);
        if UP {
            a += ua[u];
            m += uw[u];
        }
        if DOWN {
            a += da[u];
            m += dw[u];
        }
        let x = row[u];
        row[u] = if x.is_finite() { a / m } else { x };
    }
}

/// Central-difference gradients of the intensity (NaN where a neighbour is invalid or at the border).
fn compute_gradients(level: &mut LevelMaps) {
    let (w, h) = (level.width, level.height);
    let LevelMaps { intensity, gradient, .. } = level;
    let src = &*intensity;
    gradient.par_chunks_mut(w).enumerate().for_each(|(v, row)| gradient_row(src, v, h, row));
}

avx2_multiversion! {
    /// Row `v` of [`compute_gradients`] (`src`: the level's intensities, `h` rows of `row.len()`).
    fn gradient_row(src: &[f32], v: usize, h: usize, row: &mut [[f32; 2]]) {
        let w = row.len();
        if v == 0 || v + 1 >= h || w < 3 {
            row.fill([f32::NAN; 2]);
            return;
        }
        (row[0], row[w - 1]) = ([f32::NAN; 2], [f32::NAN; 2]);
        let (t, c, b) = (&src[(v - 1) * w..v * w], &src[v * w..(v + 1) * w], &src[(v + 1) * w..(v + 2) * w]);
        let n = w - 2;
        // Pixel u + 1 of the row: left c[u], right c[u + 2], up t[u + 1], down b[u + 1].
        let (l, r, up, down, out) = (&c[..n], &c[2..], &t[1..w - 1], &b[1..w - 1], &mut row[1..w - 1]);
        for u in 0..n {
            // Non-short-circuit tests and a select: branch-free, so the loop vectorises.
            let ok = l[u].is_finite() & r[u].is_finite() & up[u].is_finite() & down[u].is_finite();
            let g = [0.5 * (r[u] - l[u]), 0.5 * (down[u] - up[u])];
            out[u] = if ok { g } else { [f32::NAN; 2] };
        }
    }
}

/// Per-pixel flags of [`mark_informative_blocks`]: bit 0 when the intensity and gradient are valid, bit 1
/// when they are and the gradient is non-zero; branch-free over the row, so the loop vectorises.
#[inline(always)]
fn pixel_flags(a: &[f32], g: &[[f32; 2]], out: &mut [u8]) {
    for ((f, &x), gr) in out.iter_mut().zip(a).zip(g) {
        let ok = x.is_finite() & gr[0].is_finite();
        let moving = ok & ((gr[0] != 0.0) | (gr[1] != 0.0));
        *f = ok as u8 | ((moving as u8) << 1);
    }
}

/// Fills [`LevelMaps::informative_block`] from the intensities and gradients: a block needs four valid
/// pixels and one non-zero gradient. The per-pixel flags of the block's two rows are computed once per
/// output row (not once per block corner) and combined with byte ANDs and ORs.
fn mark_informative_blocks(level: &mut LevelMaps) {
    let (w, h) = (level.width, level.height);
    let LevelMaps { intensity, gradient, informative_block, .. } = level;
    let (a, g) = (&*intensity, &*gradient);
    informative_block.par_chunks_mut(w).enumerate().for_each_init(
        || (vec![0u8; w], vec![0u8; w]),
        |(top, bottom), (v, row)| informative_row(a, g, v, h, top, bottom, row),
    );
}

avx2_multiversion! {
    /// Row `v` of [`mark_informative_blocks`] (`top`, `bottom`: scratch rows of flags).
    fn informative_row(
        a: &[f32],
        g: &[[f32; 2]],
        v: usize,
        h: usize,
        top: &mut [u8],
        bottom: &mut [u8],
        row: &mut [u8],
    ) {
        let w = row.len();
        row.fill(0);
        if v + 1 >= h || w < 2 {
            return;
        }
        pixel_flags(&a[v * w..(v + 1) * w], &g[v * w..(v + 1) * w], top);
        pixel_flags(&a[(v + 1) * w..(v + 2) * w], &g[(v + 1) * w..(v + 2) * w], bottom);
        let n = w - 1;
        let (t0, t1, b0, b1) = (&top[..n], &top[1..], &bottom[..n], &bottom[1..]);
        for (u, m) in row[..n].iter_mut().enumerate() {
            let (all, any) = (t0[u] & t1[u] & b0[u] & b1[u], t0[u] | t1[u] | b0[u] | b1[u]);
            *m = all & (any >> 1) & 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robots::{CameraModel, Intrinsics};

    /// 3x3 binomial smoothing of the intensity (invalid pixels stay invalid and give no weight). The kernel
    /// (1 2 1)ᵀ(1 2 1) is separable and so is its validity-masked version: a row pass sums weighted values and
    /// weights, a column pass sums those and divides.
    fn smooth_intensity_ref(level: &mut LevelMaps) {
        let (w, h) = (level.width, level.height);
        let LevelMaps { intensity, scratch, scratch_w, .. } = level;
        // Rows: masked weighted sums of the three horizontal neighbours (outside the image: no weight).
        scratch.par_chunks_mut(w).zip(scratch_w.par_chunks_mut(w)).enumerate().for_each(|(v, (sa, sw))| {
            let row = &intensity[v * w..(v + 1) * w];
            let val = |u: usize| if row[u].is_finite() { (row[u], 1.0f32) } else { (0.0, 0.0) };
            for u in 0..w {
                let (mut a, mut m) = val(u);
                a *= 2.0;
                m *= 2.0;
                if u > 0 {
                    let (x, k) = val(u - 1);
                    a += x;
                    m += k;
                }
                if u + 1 < w {
                    let (x, k) = val(u + 1);
                    a += x;
                    m += k;
                }
                sa[u] = a;
                sw[u] = m;
            }
        });
        let (sa, sw) = (&*scratch, &*scratch_w);
        intensity.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
            let at = |q: usize| (&sa[q * w..(q + 1) * w], &sw[q * w..(q + 1) * w]);
            let (ca, cw) = at(v);
            let up = (v > 0).then(|| at(v - 1));
            let down = (v + 1 < h).then(|| at(v + 1));
            for u in 0..w {
                if !row[u].is_finite() {
                    continue;
                }
                let (mut a, mut m) = (2.0 * ca[u], 2.0 * cw[u]);
                if let Some((xa, xw)) = up {
                    a += xa[u];
                    m += xw[u];
                }
                if let Some((xa, xw)) = down {
                    a += xa[u];
                    m += xw[u];
                }
                row[u] = a / m;
            }
        });
    }

    /// Central-difference gradients of the intensity.
    fn compute_gradients_ref(level: &mut LevelMaps) {
        let (w, h) = (level.width, level.height);
        let LevelMaps { intensity, gradient, .. } = level;
        let src = &*intensity;
        gradient.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
            for (u, g) in row.iter_mut().enumerate() {
                *g = [f32::NAN; 2];
                if u == 0 || v == 0 || u + 1 >= w || v + 1 >= h {
                    continue;
                }
                let i = v * w + u;
                let (l, r, t, b) = (src[i - 1], src[i + 1], src[i - w], src[i + w]);
                if l.is_finite() && r.is_finite() && t.is_finite() && b.is_finite() {
                    *g = [0.5 * (r - l), 0.5 * (b - t)];
                }
            }
        });
    }

    #[test]
    fn plane_gives_constant_normals_at_every_level() {
        let cam = FusionCamera::new(&CameraModel::pinhole(Intrinsics {
            width: 64,
            height: 48,
            fx: 60.0,
            fy: 60.0,
            cx: 31.5,
            cy: 23.5,
        }));
        // Plane z = 1 + 0.5 x  → normal ∝ (0.5, 0, -1) facing the camera.
        let mut depth = vec![0.0f32; 64 * 48];
        for (i, d) in depth.iter_mut().enumerate() {
            let r = cam.ray(i);
            *d = 1.0 / (1.0 - 0.5 * r[0]);
        }
        let mut pyr = MapPyramid::new(&cam);
        pyr.set_depth(&cam, &depth);
        pyr.levels[0].intensity.iter_mut().enumerate().for_each(|(i, a)| *a = (i % 64) as f32);
        pyr.build(true, true);
        let want = {
            let n = [0.5f32, 0.0, -1.0];
            let l = norm2(n).sqrt();
            [n[0] / l, n[1] / l, n[2] / l]
        };
        for level in &pyr.levels {
            let mut count = 0;
            for n in &level.normal {
                if n[2] != 0.0 {
                    assert!((n[0] - want[0]).abs() < 1e-3 && (n[2] - want[2]).abs() < 1e-3, "{n:?}");
                    count += 1;
                }
            }
            assert!(count > level.width * level.height / 2);
            // The intensity ramps by one per level-0 column: 2^l per level pixel, away from borders.
            let g = level.gradient[(level.height / 2) * level.width + level.width / 2];
            let s = (64 / level.width) as f32;
            assert!((g[0] - s).abs() < 1e-3 && g[1].abs() < 1e-3, "{g:?}");
        }
    }

    #[test]
    fn row_sliced_smoothing_and_gradients_match_the_per_pixel_reference() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for (w, h) in [(64usize, 48usize), (3, 5), (1, 4), (17, 1)] {
            let mut a = LevelMaps::new(w, h);
            for x in a.intensity.iter_mut() {
                // Label-like steps with holes.
                *x = if rng.random_bool(0.15) { f32::NAN } else { rng.random_range(0..6) as f32 };
            }
            let mut b = a.clone();
            smooth_intensity(&mut a);
            smooth_intensity_ref(&mut b);
            let bits = |l: &LevelMaps| l.intensity.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b), "{w}x{h}");
            compute_gradients(&mut a);
            compute_gradients_ref(&mut b);
            let gbits = |l: &LevelMaps| {
                l.gradient.iter().map(|g| (g[0].to_bits(), g[1].to_bits())).collect::<Vec<_>>()
            };
            assert_eq!(gbits(&a), gbits(&b), "{w}x{h}");
            // The informative-block mask, against its definition pixel by pixel.
            mark_informative_blocks(&mut a);
            for v in 0..h {
                for u in 0..w {
                    let want = u + 1 < w && v + 1 < h && {
                        let block = [v * w + u, v * w + u + 1, (v + 1) * w + u, (v + 1) * w + u + 1];
                        block.iter().all(|&i| b.intensity[i].is_finite() && b.gradient[i][0].is_finite())
                            && block.iter().any(|&i| b.gradient[i] != [0.0, 0.0])
                    };
                    assert_eq!(a.informative_block[v * w + u] == 1, want, "{w}x{h} at {u},{v}");
                }
            }
        }
    }

    #[test]
    fn normals_from_depth_equal_normals_from_the_vertex_map() {
        let cam = FusionCamera::new(&robots::Kinect1Rig::nominal().ir);
        let n = cam.width() * cam.height();
        // A slanted plane with a step and holes.
        let depth: Vec<f32> = (0..n)
            .map(|i| {
                let (u, v) = (i % cam.width(), i / cam.width());
                if (u * 7 + v * 13) % 97 == 0 {
                    0.0
                } else {
                    1.0 + 0.001 * u as f32 + if v > 200 { 0.04 } else { 0.0 }
                }
            })
            .collect();
        let (mut a, mut b) = (MapPyramid::new(&cam), MapPyramid::new(&cam));
        a.set_depth(&cam, &depth);
        a.compute_level0_normals();
        b.compute_level0_normals_from_depth(&cam, &depth);
        assert_eq!(a.levels[0].normal, b.levels[0].normal);
        assert!(a.levels[0].normal.iter().filter(|n| n[2] != 0.0).count() > n / 2);
    }
}
