//! `MaxPool` (2-D, NCHW, float32) with the optional `Indices` output.

use rayon::prelude::*;

use super::{attr_ints, NodeCtx};
use crate::segmentation::onnx::{OnnxError, Tensor};

/// ONNX `MaxPool` for 4-D inputs, explicit pads (padding never wins), `ceil_mode` 0 or 1, `storage_order`
/// 0. `Indices` are positions in the whole input tensor flattened row-major, as the specification defines;
/// among equal values the first in row-major window order wins, a NaN always wins (as PyTorch's CPU
/// kernel does).
pub fn max_pool(ctx: &NodeCtx, x: &Tensor, want_indices: bool) -> Result<Vec<Tensor>, OnnxError> {
    let (xs, xd) = x.f32(&ctx.what("X"))?;
    if xs.len() != 4 {
        return Err(ctx.err(format!("only 2-D pooling is supported (X {xs:?})")));
    }
    if let Some(p) = ctx.attr_str("auto_pad") {
        if p != "NOTSET" {
            return Err(ctx.err(format!("auto_pad = {p} is not supported (use explicit pads)")));
        }
    }
    if ctx.attr_int("storage_order").unwrap_or(0) != 0 {
        return Err(ctx.err("storage_order = 1 (column-major indices) is not supported"));
    }
    let k = attr_ints(ctx, "kernel_shape", &[])?;
    let s = attr_ints(ctx, "strides", &[1, 1])?;
    let d = attr_ints(ctx, "dilations", &[1, 1])?;
    let p = attr_ints(ctx, "pads", &[0, 0, 0, 0])?;
    if k.len() != 2
        || s.len() != 2
        || d.len() != 2
        || p.len() != 4
        || k.iter().chain(&s).chain(&d).any(|&v| v == 0)
    {
        return Err(ctx.err(format!("bad kernel_shape {k:?}, strides {s:?}, dilations {d:?} or pads {p:?}")));
    }
    let ceil = ctx.attr_int("ceil_mode").unwrap_or(0) != 0;
    let (n, c, h, w) = (xs[0], xs[1], xs[2], xs[3]);
    let ek = [(k[0] - 1) * d[0] + 1, (k[1] - 1) * d[1] + 1];
    let span = [h + p[0] + p[2], w + p[1] + p[3]];
    if span[0] < ek[0] || span[1] < ek[1] {
        return Err(ctx.err(format!("kernel {k:?} larger than the padded input {h}x{w}")));
    }
    let out_dim = |i: usize| {
        let r = span[i] - ek[i];
        if ceil {
            let mut o = r.div_ceil(s[i]) + 1;
            // The last window must start inside the input or its left padding.
            if (o - 1) * s[i] >= [h, w][i] + p[i] {
                o -= 1;
            }
            o
        } else {
            r / s[i] + 1
        }
    };
    let (oh, ow) = (out_dim(0), out_dim(1));
    let plane = oh * ow;
    let mut vals = ctx.pool.f32s_to_overwrite(n * c * plane);
    let mut idxs = ctx.pool.i64s_to_overwrite(if want_indices { n * c * plane } else { 0 });
    // Every window inside the input (no padding, floor mode or windows that happen to fit): no bounds tests.
    let inside = p.iter().all(|&v| v == 0) && (oh - 1) * s[0] + ek[0] <= h && (ow - 1) * s[1] + ek[1] <= w;
    let work = |pi: usize, vo: &mut [f32], io: Option<&mut [i64]>| {
        let xin = &xd[pi * h * w..(pi + 1) * h * w];
        let base = (pi * h * w) as i64;
        let mut io = io;
        if inside && k == [1, 1] && s == [1, 1] {
            // The identity (PyTorch exports one to find each plane's first flat index).
            vo.copy_from_slice(xin);
            if let Some(io) = io {
                io.iter_mut().enumerate().for_each(|(i, v)| *v = base + i as i64);
            }
            return;
        }
        if inside && k == [2, 2] && d == [1, 1] {
            // The 2x2 window, in row-major order: top-left, top-right, bottom-left, bottom-right.
            for oy in 0..oh {
                let r0 = oy * s[0] * w;
                let (top, bottom) = (&xin[r0..r0 + w], &xin[r0 + w..r0 + 2 * w]);
                let vrow = &mut vo[oy * ow..(oy + 1) * ow];
                let mut irow = io.as_deref_mut().map(|io| &mut io[oy * ow..(oy + 1) * ow]);
                for (ox, v_out) in vrow.iter_mut().enumerate() {
                    let x0 = ox * s[1];
                    let (mut best, mut best_i) = (top[x0], x0);
                    for (v, pos) in
                        [(top[x0 + 1], x0 + 1), (bottom[x0], x0 + w), (bottom[x0 + 1], x0 + w + 1)]
                    {
                        if v > best || v.is_nan() {
                            best = v;
                            best_i = pos;
                        }
                    }
                    *v_out = best;
                    if let Some(irow) = irow.as_deref_mut() {
                        irow[ox] = base + (r0 + best_i) as i64;
                    }
                }
            }
            return;
        }
        if inside {
            for oy in 0..oh {
                let vrow = &mut vo[oy * ow..(oy + 1) * ow];
                let mut irow = io.as_deref_mut().map(|io| &mut io[oy * ow..(oy + 1) * ow]);
                for (ox, v_out) in vrow.iter_mut().enumerate() {
                    let first = oy * s[0] * w + ox * s[1];
                    let (mut best, mut best_i) = (xin[first], first);
                    for ki in 0..k[0] {
                        let r0 = first + ki * d[0] * w;
                        for kj in 0..k[1] {
                            let pos = r0 + kj * d[1];
                            let v = xin[pos];
                            if v > best || v.is_nan() {
                                best = v;
                                best_i = pos;
                            }
                        }
                    }
                    *v_out = best;
                    if let Some(irow) = irow.as_deref_mut() {
                        irow[ox] = base + best_i as i64;
                    }
                }
            }
            return;
        }
        for oy in 0..oh {
            for ox in 0..ow {
                let mut best = f32::NEG_INFINITY;
                let mut best_i: i64 = -1;
                for ki in 0..k[0] {
                    let iy = (oy * s[0] + ki * d[0]) as isize - p[0] as isize;
                    if iy < 0 || iy >= h as isize {
                        continue;
                    }
                    for kj in 0..k[1] {
                        let ix = (ox * s[1] + kj * d[1]) as isize - p[1] as isize;
                        if ix < 0 || ix >= w as isize {
                            continue;
                        }
                        let pos = iy as usize * w + ix as usize;
                        let v = xin[pos];
                        if best_i < 0 || v > best || v.is_nan() {
                            best = v;
                            best_i = pos as i64;
                        }
                    }
                }
                vo[oy * ow + ox] = best;
                if let Some(io) = io.as_deref_mut() {
                    io[oy * ow + ox] = base + best_i.max(0);
                }
            }
        }
    };
    if want_indices {
        vals.par_chunks_mut(plane)
            .zip(idxs.par_chunks_mut(plane))
            .enumerate()
            .for_each(|(pi, (vo, io))| work(pi, vo, Some(io)));
    } else {
        vals.par_chunks_mut(plane).enumerate().for_each(|(pi, vo)| work(pi, vo, None));
    }
    let shape = vec![n, c, oh, ow];
    let mut out = vec![Tensor::F32 { shape: shape.clone(), data: vals }];
    if want_indices {
        out.push(Tensor::I64 { shape, data: idxs });
    }
    Ok(out)
}
