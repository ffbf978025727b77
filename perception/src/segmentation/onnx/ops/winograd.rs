//! Winograd F(2x2, 3x3) for stride-1, undilated 3x3 convolutions (Lavin & Gray 2016): each 2x2 block of
//! output pixels ("tile") is `A^T [(G g G^T) ⊙ (B^T d B)] A` for the 4x4 input patch `d` under it and the
//! 3x3 kernel `g`, so a layer becomes 16 GEMMs of `m x c` transformed weights by `c x tiles` transformed
//! inputs: 16 multiplications per tile and channel pair instead of 36 (2.25x fewer). The transform
//! coefficients are 0, ±1 and ±1/2, so the result differs from the direct sum only by float rounding
//! (tests: within 1e-4 of an f64 direct convolution for 576-term sums of values in [-1, 1]).

use rayon::prelude::*;

use super::conv::{gemm, SharedOut};

/// Tiles per band are chosen so a band's transformed input (16 x c x tiles floats) is about this many floats
/// (1 MiB), to stay in a core's L2 cache between the input transform, the GEMMs and the output transform.
const BAND_FLOATS: usize = 1 << 18;

/// The 16 transformed kernels `U = G g G^T` as 16 row-major `m x c` matrices (`u[xi][mi][ci]`, xi = 4 i + j).
fn transform_weights(w: &[f32], m: usize, c: usize) -> Vec<f32> {
    let mut u = vec![0.0f32; 16 * m * c];
    for mi in 0..m {
        for ci in 0..c {
            let g = &w[(mi * c + ci) * 9..][..9];
            // t = G g (4x3): rows g0, (g0+g1+g2)/2, (g0-g1+g2)/2, g2 of the kernel's rows.
            let mut t = [[0.0f32; 3]; 4];
            for j in 0..3 {
                let (a, b, cc) = (g[j], g[3 + j], g[6 + j]);
                t[0][j] = a;
                t[1][j] = 0.5 * (a + b + cc);
                t[2][j] = 0.5 * (a - b + cc);
                t[3][j] = cc;
            }
            for (i, r) in t.iter().enumerate() {
                let v = [r[0], 0.5 * (r[0] + r[1] + r[2]), 0.5 * (r[0] - r[1] + r[2]), r[2]];
                for (j, &x) in v.iter().enumerate() {
                    u[((4 * i + j) * m + mi) * c + ci] = x;
                }
            }
        }
    }
    u
}

thread_local! {
    /// Each worker's transformed-input, product and padded-row buffers.
    static BUFS: std::cell::RefCell<(Vec<f32>, Vec<f32>, Vec<f32>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new(), Vec::new())) };
}

/// What every band of one convolution reads, and where it writes.
struct Layer<'a> {
    x: &'a [f32],
    c: usize,
    h: usize,
    wi: usize,
    /// Transformed kernels ([`transform_weights`]).
    u: &'a [f32],
    m: usize,
    bias: &'a [f32],
    pt: usize,
    pl: usize,
    oh: usize,
    ow: usize,
    relu: bool,
    out: SharedOut,
}

/// One image: `x` is `c x h x w`, `w` the `m x c x 3 x 3` kernels, output `m x oh x ow` into `out` (length
/// `m * oh * ow`), with pads (top, left), the bias and the folded ReLU.
#[allow(clippy::too_many_arguments)]
pub(super) fn conv3x3(
    x: &[f32],
    [c, h, wi]: [usize; 3],
    w: &[f32],
    m: usize,
    bias: &[f32],
    [pt, pl]: [usize; 2],
    [oh, ow]: [usize; 2],
    relu: bool,
    out: &mut [f32],
) {
    let u = transform_weights(w, m, c);
    let (th, tw) = (oh.div_ceil(2), ow.div_ceil(2));
    let band_rows = (BAND_FLOATS / (16 * c * tw).max(1)).clamp(1, th.div_ceil(2).max(1));
    let layer = Layer {
        x,
        c,
        h,
        wi,
        u: &u,
        m,
        bias,
        pt,
        pl,
        oh,
        ow,
        relu,
        out: SharedOut(out.as_mut_ptr(), out.len()),
    };
    #[cfg(target_arch = "x86_64")]
    let avx2 = is_x86_feature_detected!("avx2");
    (0..th.div_ceil(band_rows)).into_par_iter().for_each(|bi| {
        let rows = bi * band_rows..((bi + 1) * band_rows).min(th);
        BUFS.with_borrow_mut(|bufs| {
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: the CPU has AVX2 (checked above).
                unsafe { band_avx2(&layer, rows, bufs) };
                return;
            }
            band(&layer, rows, bufs);
        });
    });
}

/// [`band`] compiled for AVX2 (8-wide transforms; the same operations in the same order, so the same bits).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn band_avx2(l: &Layer, tile_rows: std::ops::Range<usize>, bufs: &mut (Vec<f32>, Vec<f32>, Vec<f32>)) {
    band(l, tile_rows, bufs);
}

/// Tile rows `tile_rows` of one layer: input transform, 16 GEMMs, output transform into the output rows
/// 2 * tile_rows (which no other band writes).
#[inline(always)]
fn band(l: &Layer, tile_rows: std::ops::Range<usize>, (v, prod, rows): &mut (Vec<f32>, Vec<f32>, Vec<f32>)) {
    let Layer { x, c, h, wi, u, m, bias, pt, pl, oh, ow, relu, out: o_ptr } = *l;
    let (tr0, tr1) = (tile_rows.start, tile_rows.end);
    let tw = ow.div_ceil(2);
    let nt = (tr1 - tr0) * tw;
    let plane = oh * ow;
    // One padded input row split into its even and odd columns (padded column j = input column j - pl): tile tx
    // reads padded columns 2 tx .. 2 tx + 3 = even[tx], odd[tx], even[tx + 1], odd[tx + 1].
    let hw = tw + 1;
    v.resize(16 * c * nt, 0.0);
    prod.resize(16 * m * nt, 0.0);
    rows.resize(18 * hw, 0.0);
    // Input transform: V[xi][ci][t] = (B^T d B)[xi] of the patch of tile t in channel ci.
    for ci in 0..c {
        let xc = &x[ci * h * wi..(ci + 1) * h * wi];
        for ty in tr0..tr1 {
            // rows[0..8]: input rows 2 ty + i - pt (i = 0..4), even and odd halves; rows[8..16]: B^T d.
            let (d, t) = rows.split_at_mut(8 * hw);
            let (t, padded) = t.split_at_mut(8 * hw);
            for (i, (even, odd)) in d.chunks_exact_mut(2 * hw).map(|r| r.split_at_mut(hw)).enumerate() {
                let iy = (2 * ty + i) as isize - pt as isize;
                if iy < 0 || iy as usize >= h {
                    even.fill(0.0);
                    odd.fill(0.0);
                    continue;
                }
                let src = &xc[iy as usize * wi..(iy as usize + 1) * wi];
                padded.fill(0.0);
                let n = wi.min(2 * hw - pl.min(2 * hw));
                padded[pl.min(2 * hw)..][..n].copy_from_slice(&src[..n]);
                for ((e, o), pair) in even.iter_mut().zip(odd.iter_mut()).zip(padded.chunks_exact(2)) {
                    *e = pair[0];
                    *o = pair[1];
                }
            }
            // B^T d: rows d0 - d2, d1 + d2, d2 - d1, d1 - d3 (even and odd halves alike).
            let (d01, d23) = d.split_at(4 * hw);
            let (d0, d1) = d01.split_at(2 * hw);
            let (d2, d3) = d23.split_at(2 * hw);
            let (t01, t23) = t.split_at_mut(4 * hw);
            let (t0, t1) = t01.split_at_mut(2 * hw);
            let (t2, t3) = t23.split_at_mut(2 * hw);
            for (((((((o0, o1), o2), o3), &a), &b), &cc), &dd) in t0
                .iter_mut()
                .zip(t1.iter_mut())
                .zip(t2.iter_mut())
                .zip(t3.iter_mut())
                .zip(d0.iter())
                .zip(d1.iter())
                .zip(d2.iter())
                .zip(d3.iter())
            {
                *o0 = a - cc;
                *o1 = b + cc;
                *o2 = cc - b;
                *o3 = b - dd;
            }
            // (B^T d) B along each tile's columns, written to V.
            let t_base = (ty - tr0) * tw;
            for (i, tr) in [&*t0, &*t1, &*t2, &*t3].into_iter().enumerate() {
                let (even, odd) = tr.split_at(hw);
                let mut dst = [0usize; 4].map(|_| &mut [][..]);
                let mut rest = &mut v[..];
                // The four destinations xi = 4 i + j (j = 0..4) lie c * nt apart.
                let first = ((4 * i) * c + ci) * nt + t_base;
                rest = &mut rest[first..];
                for (j, slot) in dst.iter_mut().enumerate() {
                    let (head, tail) =
                        std::mem::take(&mut rest).split_at_mut(if j < 3 { c * nt } else { tw });
                    *slot = &mut head[..tw];
                    rest = tail;
                }
                let [v0, v1, v2, v3] = dst;
                let (e0, e1) = (&even[..tw], &even[1..=tw]);
                let (o0, o1) = (&odd[..tw], &odd[1..=tw]);
                for tx in 0..tw {
                    v0[tx] = e0[tx] - e1[tx];
                    v1[tx] = o0[tx] + e1[tx];
                    v2[tx] = e1[tx] - o0[tx];
                    v3[tx] = o0[tx] - o1[tx];
                }
            }
        }
    }
    // 16 GEMMs: prod[xi] (m x nt) = U[xi] (m x c) * V[xi] (c x nt).
    for xi in 0..16 {
        let (a, b) = (&u[xi * m * c..][..m * c], &v[xi * c * nt..][..c * nt]);
        let dst = &mut prod[xi * m * nt..][..m * nt];
        // SAFETY: `dst` is this worker's own buffer of m rows of nt floats.
        unsafe { gemm(m, c, nt, a, c, b, nt, dst.as_mut_ptr(), nt) };
    }
    // Output transform A^T P A per tile, bias, ReLU, and the write of this band's output rows.
    let (y0, y1) = rows.split_at_mut(9 * hw);
    for (mi, &bm) in bias.iter().enumerate() {
        for ty in tr0..tr1 {
            let t_base = (ty - tr0) * tw;
            let p: [&[f32]; 16] = std::array::from_fn(|xi| &prod[(xi * m + mi) * nt + t_base..][..tw]);
            // Output row 2 ty + a, tile column tx -> y_a[2 tx], y_a[2 tx + 1]; the four outputs of
            // each tile are first formed in contiguous rows (q[2 a + b][tx]), then interleaved.
            let (q, _) = y1.split_at_mut(4 * tw);
            let (q01, q23) = q.split_at_mut(2 * tw);
            let (q0, q1) = q01.split_at_mut(tw);
            let (q2, q3) = q23.split_at_mut(tw);
            let p: [&[f32]; 16] = std::array::from_fn(|xi| &p[xi][..tw]);
            for tx in 0..tw {
                // s_a[j] = row a of A^T P: a = 0: P0j + P1j + P2j, a = 1: P1j - P2j - P3j.
                let s0: [f32; 4] = std::array::from_fn(|j| p[j][tx] + p[4 + j][tx] + p[8 + j][tx]);
                let s1: [f32; 4] = std::array::from_fn(|j| p[4 + j][tx] - p[8 + j][tx] - p[12 + j][tx]);
                q0[tx] = s0[0] + s0[1] + s0[2] + bm;
                q1[tx] = s0[1] - s0[2] - s0[3] + bm;
                q2[tx] = s1[0] + s1[1] + s1[2] + bm;
                q3[tx] = s1[1] - s1[2] - s1[3] + bm;
            }
            let (r0, r1) = y0.split_at_mut(2 * tw);
            let r1 = &mut r1[..2 * tw];
            for (pair, (&a, &b)) in r0.chunks_exact_mut(2).zip(q0.iter().zip(q1.iter())) {
                pair[0] = a;
                pair[1] = b;
            }
            for (pair, (&a, &b)) in r1.chunks_exact_mut(2).zip(q2.iter().zip(q3.iter())) {
                pair[0] = a;
                pair[1] = b;
            }
            for (a, r) in [&*r0, &*r1].into_iter().enumerate() {
                let oy = 2 * ty + a;
                if oy >= oh {
                    break;
                }
                // SAFETY: row `oy` of plane `mi` lies in this band's rows 2 tr0 .. 2 tr1, which no other
                // band writes; `out` outlives the loop.
                let orow = unsafe { std::slice::from_raw_parts_mut(o_ptr.at(mi * plane + oy * ow), ow) };
                if relu {
                    orow.iter_mut().zip(r).for_each(|(o, &v)| *o = v.max(0.0));
                } else {
                    orow.copy_from_slice(&r[..ow]);
                }
            }
        }
    }
}
