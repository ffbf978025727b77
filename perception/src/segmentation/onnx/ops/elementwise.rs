//! `Relu`, the broadcasting binary operators `Add`, `Sub`, `Mul` and inference-mode `BatchNormalization`.

use rayon::prelude::*;

use super::NodeCtx;
use crate::segmentation::onnx::tensor::strides;
use crate::segmentation::onnx::{OnnxError, Tensor};

/// `Relu` (float32).
pub fn relu(ctx: &NodeCtx, x: &Tensor) -> Result<Tensor, OnnxError> {
    let (s, d) = x.f32(&ctx.what("X"))?;
    Ok(Tensor::F32 { shape: s.to_vec(), data: d.par_iter().map(|&v| v.max(0.0)).collect() })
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

/// For each output element, the element index of an input of shape `s` broadcast to `out`.
fn broadcast_index(s: &[usize], out: &[usize]) -> Vec<usize> {
    let r = out.len();
    let st = strides(s);
    // Input strides aligned to the output rank; 0 along broadcast axes.
    let aligned: Vec<usize> = (0..r)
        .map(|i| if i + s.len() >= r && s[i + s.len() - r] != 1 { st[i + s.len() - r] } else { 0 })
        .collect();
    let n: usize = out.iter().product();
    let ost = strides(out);
    (0..n)
        .map(|lin| {
            let mut rem = lin;
            let mut idx = 0;
            for ax in 0..r {
                let q = rem / ost[ax];
                rem %= ost[ax];
                idx += q * aligned[ax];
            }
            idx
        })
        .collect()
}

fn apply<T: Copy + Send + Sync>(
    a: &[T],
    sa: &[usize],
    b: &[T],
    sb: &[usize],
    out: &[usize],
    f: impl Fn(T, T) -> T + Sync,
) -> Vec<T> {
    if sa == out && sb == out {
        return a.par_iter().zip(b).map(|(&x, &y)| f(x, y)).collect();
    }
    let ia = broadcast_index(sa, out);
    let ib = broadcast_index(sb, out);
    ia.par_iter().zip(&ib).map(|(&i, &j)| f(a[i], b[j])).collect()
}

/// `Add`, `Sub` or `Mul` with broadcasting; both inputs of one type (float32 or int64; integer arithmetic wraps
/// like the two's-complement hardware ONNX runtimes use).
pub fn binary(ctx: &NodeCtx, a: &Tensor, b: &Tensor) -> Result<Tensor, OnnxError> {
    let out = broadcast_shape(ctx, a.shape(), b.shape())?;
    match (a, b) {
        (Tensor::F32 { shape: sa, data: da }, Tensor::F32 { shape: sb, data: db }) => {
            let data = match ctx.op {
                "Add" => apply(da, sa, db, sb, &out, |x, y| x + y),
                "Sub" => apply(da, sa, db, sb, &out, |x, y| x - y),
                _ => apply(da, sa, db, sb, &out, |x, y| x * y),
            };
            Ok(Tensor::F32 { shape: out, data })
        }
        (Tensor::I64 { shape: sa, data: da }, Tensor::I64 { shape: sb, data: db }) => {
            let data = match ctx.op {
                "Add" => apply(da, sa, db, sb, &out, i64::wrapping_add),
                "Sub" => apply(da, sa, db, sb, &out, i64::wrapping_sub),
                _ => apply(da, sa, db, sb, &out, i64::wrapping_mul),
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
