//! `Conv` (2-D, NCHW, float32): Winograd F(2x2, 3x3) for stride-1 3x3 kernels on 16 or more channels, else
//! im2col over bands of output rows (in parallel) and one GEMM per band.

use rayon::prelude::*;

use super::{attr_ints, NodeCtx};
use crate::segmentation::onnx::{OnnxError, Tensor};

/// Output rows per parallel band are chosen so a band has about this many output pixels.
const BAND_PIXELS: usize = 4096;

/// Stride-1 3x3 convolutions with at least this many input channels run as Winograd F(2x2, 3x3)
/// ([`super::winograd`]); below it the transforms cost more than the multiplications they save.
const WINOGRAD_MIN_CHANNELS: usize = 16;

/// ONNX `Conv` with `group = 1`, explicit pads (or `auto_pad = NOTSET`), any kernel, stride and dilation.
pub fn conv(ctx: &NodeCtx, x: &Tensor, w: &Tensor, b: Option<&Tensor>) -> Result<Tensor, OnnxError> {
    let (xs, xd) = x.f32(&ctx.what("X"))?;
    let (ws, wd) = w.f32(&ctx.what("W"))?;
    if xs.len() != 4 || ws.len() != 4 {
        return Err(ctx.err(format!("only 2-D convolution is supported (X {xs:?}, W {ws:?})")));
    }
    let group = ctx.attr_int("group").unwrap_or(1);
    if group != 1 {
        return Err(ctx.err(format!("group = {group} is not supported (only 1)")));
    }
    if let Some(p) = ctx.attr_str("auto_pad") {
        if p != "NOTSET" {
            return Err(ctx.err(format!("auto_pad = {p} is not supported (use explicit pads)")));
        }
    }
    let (n, c, h, wi) = (xs[0], xs[1], xs[2], xs[3]);
    let (m, wc, kh, kw) = (ws[0], ws[1], ws[2], ws[3]);
    if wc != c {
        return Err(ctx.err(format!("weight has {wc} input channels, input has {c}")));
    }
    let strides = attr_ints(ctx, "strides", &[1, 1])?;
    let dil = attr_ints(ctx, "dilations", &[1, 1])?;
    let pads = attr_ints(ctx, "pads", &[0, 0, 0, 0])?;
    if strides.len() != 2 || dil.len() != 2 || pads.len() != 4 || strides.iter().chain(&dil).any(|&v| v == 0)
    {
        return Err(ctx.err(format!("bad strides {strides:?}, dilations {dil:?} or pads {pads:?}")));
    }
    let (sh, sw, dh, dw) = (strides[0], strides[1], dil[0], dil[1]);
    let (pt, pl, pb, pr) = (pads[0], pads[1], pads[2], pads[3]);
    let ekh = (kh - 1) * dh + 1;
    let ekw = (kw - 1) * dw + 1;
    if h + pt + pb < ekh || wi + pl + pr < ekw {
        return Err(ctx.err(format!("kernel {kh}x{kw} larger than the padded input {h}x{wi}")));
    }
    let oh = (h + pt + pb - ekh) / sh + 1;
    let ow = (wi + pl + pr - ekw) / sw + 1;
    let bias: Vec<f32> = match b {
        Some(b) => {
            let (bs, bd) = b.f32(&ctx.what("B"))?;
            if bs.iter().product::<usize>() != m {
                return Err(ctx.err(format!("bias has shape {bs:?}, expected [{m}]")));
            }
            bd.to_vec()
        }
        None => vec![0.0; m],
    };
    let k = c * kh * kw;
    let plane = oh * ow;
    let mut out = ctx.pool.f32s_to_overwrite(n * m * plane);
    let band_rows = (BAND_PIXELS / ow.max(1)).max(1);
    let pointwise = kh == 1 && kw == 1 && sh == 1 && sw == 1 && pt == 0 && pl == 0 && pb == 0 && pr == 0;
    let relu = ctx.fused_relu;
    let winograd =
        kh == 3 && kw == 3 && sh == 1 && sw == 1 && dh == 1 && dw == 1 && c >= WINOGRAD_MIN_CHANNELS;
    for img in 0..n {
        if winograd {
            let xin = &xd[img * c * h * wi..(img + 1) * c * h * wi];
            let o = &mut out[img * m * plane..(img + 1) * m * plane];
            super::winograd::conv3x3(xin, [c, h, wi], wd, m, &bias, [pt, pl], [oh, ow], relu, o);
            continue;
        }
        let xin = &xd[img * c * h * wi..(img + 1) * c * h * wi];
        let o = &mut out[img * m * plane..(img + 1) * m * plane];
        // Each band writes its own columns `r0*ow..r1*ow` of every output channel's plane.
        let o_ptr = SharedOut(o.as_mut_ptr(), o.len());
        (0..oh.div_ceil(band_rows)).into_par_iter().for_each(|bi| {
            let r0 = bi * band_rows;
            let r1 = (r0 + band_rows).min(oh);
            let p = (r1 - r0) * ow;
            let start = r0 * ow;
            // SAFETY: `start + p <= plane`; bands are disjoint column ranges of `o`, so no two threads write the
            // same element, and `o` outlives the parallel loop.
            let c_band = unsafe { o_ptr.columns(start, plane) };
            if pointwise {
                // B = X[:, r0*W..r1*W] read in place: row stride h*w, column stride 1.
                // SAFETY: `c_band` holds this band's `m` rows of `p` columns, `plane` apart (see above).
                unsafe { gemm(m, k, p, wd, k, &xin[start..], h * wi, c_band, plane) };
            } else {
                COL.with_borrow_mut(|col| {
                    col.resize(k * p, 0.0);
                    im2col(xin, [c, h, wi], [kh, kw], [sh, sw], [dh, dw], [pt, pl], r0..r1, ow, col);
                    // SAFETY: as for the pointwise case.
                    unsafe { gemm(m, k, p, wd, k, col, p, c_band, plane) };
                });
            }
            // Epilogue on the band while it is in cache: bias, then the folded ReLU.
            for (mi, &bm) in bias.iter().enumerate() {
                // SAFETY: as above; row `mi` of this band.
                let dst = unsafe { std::slice::from_raw_parts_mut(c_band.add(mi * plane), p) };
                if relu {
                    dst.iter_mut().for_each(|d| *d = (*d + bm).max(0.0));
                } else {
                    dst.iter_mut().for_each(|d| *d += bm);
                }
            }
        });
    }
    Ok(Tensor::F32 { shape: vec![n, m, oh, ow], data: out })
}

thread_local! {
    /// Each worker's im2col buffer, kept between bands and calls.
    static COL: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The output of one image (`m` planes of `plane` floats), shared by the bands that write disjoint columns
/// (or rows, [`super::winograd`]).
#[derive(Clone, Copy)]
pub(super) struct SharedOut(pub(super) *mut f32, pub(super) usize);

// SAFETY: only used for disjoint writes from the bands of one convolution (see `conv`).
unsafe impl Send for SharedOut {}
unsafe impl Sync for SharedOut {}

impl SharedOut {
    /// Pointer to column `start` of plane 0.
    ///
    /// # Safety
    /// `start < plane` and `plane` divides the length; the caller writes only its own columns.
    unsafe fn columns(self, start: usize, plane: usize) -> *mut f32 {
        debug_assert!(start < plane && self.1.is_multiple_of(plane));
        // SAFETY: in bounds by the contract above.
        unsafe { self.0.add(start) }
    }

    /// Pointer to element `offset`.
    ///
    /// # Safety
    /// `offset` is in bounds; the caller writes only elements no other thread touches.
    pub(super) unsafe fn at(self, offset: usize) -> *mut f32 {
        debug_assert!(offset < self.1);
        // SAFETY: in bounds by the contract above.
        unsafe { self.0.add(offset) }
    }
}

/// im2col of output rows `rows` (output width `ow`): row `(ci*kh + ki)*kw + kj` of `col` (row length
/// `rows.len() * ow`) holds the input pixel under kernel tap (ki, kj) of channel `ci` for each output pixel,
/// zero in the padding.
#[allow(clippy::too_many_arguments)]
fn im2col(
    xin: &[f32],
    [c, h, wi]: [usize; 3],
    [kh, kw]: [usize; 2],
    [sh, sw]: [usize; 2],
    [dh, dw]: [usize; 2],
    [pt, pl]: [usize; 2],
    rows: std::ops::Range<usize>,
    ow: usize,
    col: &mut [f32],
) {
    let p = rows.len() * ow;
    for ci in 0..c {
        let xc = &xin[ci * h * wi..(ci + 1) * h * wi];
        for ki in 0..kh {
            for kj in 0..kw {
                let row = &mut col[((ci * kh + ki) * kw + kj) * p..][..p];
                for (ry, oy) in rows.clone().enumerate() {
                    let iy = (oy * sh + ki * dh) as isize - pt as isize;
                    let dst = &mut row[ry * ow..(ry + 1) * ow];
                    if iy < 0 || iy >= h as isize {
                        dst.fill(0.0);
                        continue;
                    }
                    let src = &xc[iy as usize * wi..(iy as usize + 1) * wi];
                    if sw == 1 {
                        // ix = ox + shift: one shifted copy, zeros where it leaves the row.
                        let shift = (kj * dw) as isize - pl as isize;
                        let lo = (-shift).clamp(0, ow as isize) as usize;
                        let hi = (wi as isize - shift).clamp(lo as isize, ow as isize) as usize;
                        dst[..lo].fill(0.0);
                        dst[hi..].fill(0.0);
                        let s0 = (lo as isize + shift) as usize;
                        dst[lo..hi].copy_from_slice(&src[s0..s0 + (hi - lo)]);
                        continue;
                    }
                    for (ox, d) in dst.iter_mut().enumerate() {
                        let ix = (ox * sw + kj * dw) as isize - pl as isize;
                        *d = if ix >= 0 && (ix as usize) < wi { src[ix as usize] } else { 0.0 };
                    }
                }
            }
        }
    }
}

/// `c (m x p, row stride ldc) = a (m x k, row stride lda) * b (k x p, row stride ldb)`.
///
/// # Safety
/// `c` must point to `m` rows of `p` writable floats `ldc` apart that nothing else reads or writes meanwhile
/// (the bands of [`conv`]).
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn gemm(
    m: usize,
    k: usize,
    p: usize,
    a: &[f32],
    lda: usize,
    b: &[f32],
    ldb: usize,
    c: *mut f32,
    ldc: usize,
) {
    assert!(a.len() >= (m.max(1) - 1) * lda + k && ldc >= p);
    assert!(k == 0 || b.len() >= (k - 1) * ldb + p);
    // SAFETY: the asserts above keep every element sgemm reads inside `a` and `b`; `c` is valid for the writes
    // by the caller's contract and does not alias the inputs.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            p,
            1.0,
            a.as_ptr(),
            lda as isize,
            1,
            b.as_ptr(),
            ldb as isize,
            1,
            0.0,
            c,
            ldc as isize,
            1,
        );
    }
}
