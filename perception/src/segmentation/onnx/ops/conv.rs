//! `Conv` (2-D, NCHW, float32): im2col over bands of output rows (in parallel) and one GEMM per band.

use rayon::prelude::*;

use super::{attr_ints, NodeCtx};
use crate::segmentation::onnx::{OnnxError, Tensor};

/// Output rows per parallel band are chosen so a band has about this many output pixels.
const BAND_PIXELS: usize = 4096;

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
    let mut out = vec![0.0f32; n * m * plane];
    let band_rows = (BAND_PIXELS / ow.max(1)).max(1);
    let pointwise = kh == 1 && kw == 1 && sh == 1 && sw == 1 && pt == 0 && pl == 0 && pb == 0 && pr == 0;
    for img in 0..n {
        let xin = &xd[img * c * h * wi..(img + 1) * c * h * wi];
        let bands: Vec<(usize, Vec<f32>)> = (0..oh.div_ceil(band_rows))
            .into_par_iter()
            .map(|bi| {
                let r0 = bi * band_rows;
                let r1 = (r0 + band_rows).min(oh);
                let p = (r1 - r0) * ow;
                let mut res = vec![0.0f32; m * p];
                if pointwise {
                    // B = X[:, r0*W..r1*W] read in place: row stride h*w, column stride 1.
                    let off = r0 * wi;
                    gemm(m, k, p, wd, k, &xin[off..], h * wi, &mut res);
                } else {
                    let mut col = vec![0.0f32; k * p];
                    for ci in 0..c {
                        let xc = &xin[ci * h * wi..(ci + 1) * h * wi];
                        for ki in 0..kh {
                            for kj in 0..kw {
                                let row = &mut col[((ci * kh + ki) * kw + kj) * p..][..p];
                                for (ry, oy) in (r0..r1).enumerate() {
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
                                        let hi =
                                            (wi as isize - shift).clamp(lo as isize, ow as isize) as usize;
                                        dst[..lo].fill(0.0);
                                        dst[hi..].fill(0.0);
                                        let s0 = (lo as isize + shift) as usize;
                                        dst[lo..hi].copy_from_slice(&src[s0..s0 + (hi - lo)]);
                                        continue;
                                    }
                                    for (ox, d) in dst.iter_mut().enumerate() {
                                        let ix = (ox * sw + kj * dw) as isize - pl as isize;
                                        *d = if ix >= 0 && (ix as usize) < wi {
                                            src[ix as usize]
                                        } else {
                                            0.0
                                        };
                                    }
                                }
                            }
                        }
                    }
                    gemm(m, k, p, wd, k, &col, p, &mut res);
                }
                (r0 * ow, res)
            })
            .collect();
        let o = &mut out[img * m * plane..(img + 1) * m * plane];
        for (start, res) in bands {
            let p = res.len() / m.max(1);
            for mi in 0..m {
                let dst = &mut o[mi * plane + start..mi * plane + start + p];
                let src = &res[mi * p..(mi + 1) * p];
                if ctx.fused_relu {
                    dst.iter_mut().zip(src).for_each(|(d, s)| *d = (s + bias[mi]).max(0.0));
                } else {
                    dst.iter_mut().zip(src).for_each(|(d, s)| *d = s + bias[mi]);
                }
            }
        }
    }
    Ok(Tensor::F32 { shape: vec![n, m, oh, ow], data: out })
}

/// `c (m x p, row-major, contiguous) = a (m x k, row stride lda) * b (k x p, row stride ldb)`.
#[allow(clippy::too_many_arguments)]
fn gemm(m: usize, k: usize, p: usize, a: &[f32], lda: usize, b: &[f32], ldb: usize, c: &mut [f32]) {
    assert!(a.len() >= (m.max(1) - 1) * lda + k && c.len() >= m * p);
    assert!(k == 0 || b.len() >= (k - 1) * ldb + p);
    // SAFETY: the asserts above keep every element sgemm touches inside `a`, `b` and `c`; `c` is exclusively
    // borrowed and does not alias the inputs.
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
            c.as_mut_ptr(),
            p as isize,
            1,
        );
    }
}
