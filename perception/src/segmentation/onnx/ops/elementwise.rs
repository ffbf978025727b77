//! `Relu`, the broadcasting binary operators `Add`, `Sub`, `Mul` and inference-mode `BatchNormalization`.

use rayon::prelude::*;

use super::NodeCtx;
use crate::segmentation::onnx::tensor::strides;
use crate::segmentation::onnx::{OnnxError, Tensor};

/// `Relu` (float32).
pub fn relu(ctx: &NodeCtx, x: &Tensor) -> Result<Tensor, OnnxError> {
    let (s, d) = x.f32(&ctx.what("X"))?;
    let mut out = ctx.pool.f32s_to_overwrite(d.len());
    out.par_iter_mut().zip(d).for_each(|(o, &v)| *o = v.max(0.0));
    Ok(Tensor::F32 { shape: s.to_vec(), data: out })
}

/// Multidirectional (numpy) broadcast of two shapes.
fn broadcast_shape(ctx: &NodeCtx, a: &[usize], b: &[usize]) -> Result<Vec<usize>, OnnxError> {
    let r = a.len().max(b.len());
    (0..r)
        .map(|i| {
            let da = if i + a.len() >= r { a[i + a.len() - r] } else { 1 };
            let db = if i + b.len() >= r { b[i + b.len() - r] } else { 1 };
            match (da, db) {
                _ if da == db => Ok(da),
                (1, _) => Ok(db),
                (_, 1) => Ok(da),
                _ => Err(ctx.err(format!("shapes {a:?} and {b:?} do not broadcast"))),
            }
        })
        .collect()
}

/// Strides of an input of shape `s` broadcast to `out` (aligned to the output rank; 0 along broadcast axes).
fn broadcast_strides(s: &[usize], out: &[usize]) -> Vec<usize> {
    let r = out.len();
    let st = strides(s);
    (0..r)
        .map(|i| if i + s.len() >= r && s[i + s.len() - r] != 1 { st[i + s.len() - r] } else { 0 })
        .collect()
}

/// Output elements per parallel chunk of a broadcasting operation (whole rows of the last axis).
const CHUNK_ELEMS: usize = 1 << 14;

#[allow(clippy::too_many_arguments)]
fn apply<T: Copy + Send + Sync>(
    alloc: impl FnOnce(usize) -> Vec<T>,
    a: &[T],
    sa: &[usize],
    b: &[T],
    sb: &[usize],
    out: &[usize],
    f: impl Fn(T, T) -> T + Sync,
) -> Vec<T> {
    let n: usize = out.iter().product();
    let mut res = alloc(n);
    if sa == out && sb == out {
        res.par_iter_mut().zip(a.par_iter().zip(b)).for_each(|(d, (&x, &y))| *d = f(x, y));
        return res;
    }
    let r = out.len();
    if n == 0 || r == 0 {
        res.iter_mut().for_each(|d| *d = f(a[0], b[0]));
        return res;
    }
    let (ta, tb) = (broadcast_strides(sa, out), broadcast_strides(sb, out));
    // Rows of the last axis: the offsets of both inputs are found once per row (one division per axis), then
    // the row runs with constant strides (0 or 1 for a row-major input).
    let row = out[r - 1];
    let (ia, ib) = (ta[r - 1], tb[r - 1]);
    let ost = strides(out);
    let rows_per_chunk = (CHUNK_ELEMS / row.max(1)).max(1);
    res.par_chunks_mut(rows_per_chunk * row).enumerate().for_each(|(ci, chunk)| {
        for (k, dst) in chunk.chunks_mut(row).enumerate() {
            let lin = (ci * rows_per_chunk + k) * row;
            let (mut oa, mut ob, mut rem) = (0, 0, lin);
            for ax in 0..r - 1 {
                let q = rem / ost[ax];
                rem %= ost[ax];
                oa += q * ta[ax];
                ob += q * tb[ax];
            }
            match (ia, ib) {
                (1, 0) => {
                    let y = b[ob];
                    dst.iter_mut().zip(&a[oa..oa + row]).for_each(|(d, &x)| *d = f(x, y));
                }
                (0, 1) => {
                    let x = a[oa];
                    dst.iter_mut().zip(&b[ob..ob + row]).for_each(|(d, &y)| *d = f(x, y));
                }
                _ => dst.iter_mut().enumerate().for_each(|(j, d)| *d = f(a[oa + j * ia], b[ob + j * ib])),
            }
        }
    });
    res
}

/// `Add`, `Sub` or `Mul` with broadcasting; both inputs of one type (float32 or int64; integer arithmetic wraps
/// like the two's-complement hardware ONNX runtimes use).
pub fn binary(ctx: &NodeCtx, a: &Tensor, b: &Tensor) -> Result<Tensor, OnnxError> {
    let out = broadcast_shape(ctx, a.shape(), b.shape())?;
    let fa = |n| ctx.pool.f32s_to_overwrite(n);
    let ia = |n| ctx.pool.i64s_to_overwrite(n);
    match (a, b) {
        (Tensor::F32 { shape: sa, data: da }, Tensor::F32 { shape: sb, data: db }) => {
            let data = match ctx.op {
                "Add" => apply(fa, da, sa, db, sb, &out, |x, y| x + y),
                "Sub" => apply(fa, da, sa, db, sb, &out, |x, y| x - y),
                _ => apply(fa, da, sa, db, sb, &out, |x, y| x * y),
            };
            Ok(Tensor::F32 { shape: out, data })
        }
        (Tensor::I64 { shape: sa, data: da }, Tensor::I64 { shape: sb, data: db }) => {
            let data = match ctx.op {
                "Add" => apply(ia, da, sa, db, sb, &out, i64::wrapping_add),
                "Sub" => apply(ia, da, sa, db, sb, &out, i64::wrapping_sub),
                _ => apply(ia, da, sa, db, sb, &out, i64::wrapping_mul),
            };
            Ok(Tensor::I64 { shape: out, data })
        }
        _ => Err(ctx.err(format!("inputs of different types ({} and {})", a.type_name(), b.type_name()))),
    }
}

/// Inference-mode `BatchNormalization` on NC... tensors: `y = scale * (x - mean) / sqrt(var + epsilon) + B`
/// per channel.
pub fn batch_norm(
    ctx: &NodeCtx,
    x: &Tensor,
    scale: &Tensor,
    bias: &Tensor,
    mean: &Tensor,
    var: &Tensor,
) -> Result<Tensor, OnnxError> {
    if ctx.attr_int("training_mode").unwrap_or(0) != 0 {
        return Err(ctx.err("training_mode = 1 is not supported"));
    }
    let eps = ctx.attr_float("epsilon").unwrap_or(1e-5);
    let (xs, xd) = x.f32(&ctx.what("X"))?;
    if xs.len() < 2 {
        return Err(ctx.err(format!("input of shape {xs:?} has no channel axis")));
    }
    let c = xs[1];
    let get = |t: &Tensor, what: &str| -> Result<Vec<f32>, OnnxError> {
        let (s, d) = t.f32(&ctx.what(what))?;
        if d.len() != c {
            return Err(ctx.err(format!("{what} has shape {s:?}, expected [{c}]")));
        }
        Ok(d.to_vec())
    };
    let (g, b, m, v) = (get(scale, "scale")?, get(bias, "B")?, get(mean, "mean")?, get(var, "var")?);
    let inner: usize = xs[2..].iter().product();
    let mut out = xd.to_vec();
    out.par_chunks_mut(inner.max(1)).enumerate().for_each(|(k, chunk)| {
        let ch = k % c;
        let a = g[ch] / (v[ch] + eps).sqrt();
        let o = b[ch] - a * m[ch];
        chunk.iter_mut().for_each(|y| *y = a * *y + o);
    });
    Ok(Tensor::F32 { shape: xs.to_vec(), data: out })
}
