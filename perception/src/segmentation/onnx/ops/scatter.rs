//! `ScatterElements` (reduction `none`): SegNet's max-unpooling as exported from PyTorch.

use rayon::prelude::*;

use super::NodeCtx;
use crate::segmentation::onnx::tensor::strides;
use crate::segmentation::onnx::{OnnxError, Tensor};

/// `out = data; out[i_0, .., idx[i], .., i_r] = updates[i]` along `axis`, for float32 or int64 data. Indices may
/// be negative (counted from the end); out-of-range indices are errors.
pub fn scatter_elements(
    ctx: &NodeCtx,
    data: &Tensor,
    indices: &Tensor,
    updates: &Tensor,
) -> Result<Tensor, OnnxError> {
    let copy = match data {
        Tensor::F32 { shape, data } => {
            let mut v = ctx.pool.f32s_to_overwrite(data.len());
            v.copy_from_slice(data);
            Tensor::F32 { shape: shape.clone(), data: v }
        }
        Tensor::I64 { shape, data } => {
            let mut v = ctx.pool.i64s_to_overwrite(data.len());
            v.copy_from_slice(data);
            Tensor::I64 { shape: shape.clone(), data: v }
        }
    };
    scatter_elements_owned(ctx, copy, indices, updates)
}

/// [`scatter_elements`] into a `data` tensor the caller gives up (written in place).
pub fn scatter_elements_owned(
    ctx: &NodeCtx,
    data: Tensor,
    indices: &Tensor,
    updates: &Tensor,
) -> Result<Tensor, OnnxError> {
    if let Some(r) = ctx.attr_str("reduction") {
        if r != "none" {
            return Err(ctx.err(format!("reduction = {r} is not supported (only none)")));
        }
    }
    let ds = data.shape().to_vec();
    let (is, id) = indices.i64(&ctx.what("indices"))?;
    if updates.shape() != is {
        return Err(ctx.err(format!("updates shape {:?} differs from indices shape {is:?}", updates.shape())));
    }
    if is.len() != ds.len() {
        return Err(ctx.err(format!("indices rank {} differs from data rank {}", is.len(), ds.len())));
    }
    let r = ds.len() as i64;
    let axis = ctx.attr_int("axis").unwrap_or(0);
    if axis < -r || axis >= r {
        return Err(ctx.err(format!("axis {axis} out of range for rank {r}")));
    }
    let axis = axis.rem_euclid(r.max(1)) as usize;
    if is.iter().zip(&ds).enumerate().any(|(i, (a, b))| i != axis && a > b) {
        return Err(ctx.err(format!("indices shape {is:?} exceeds data shape {ds:?}")));
    }
    let dst = strides(&ds);
    let dim = ds[axis] as i64;
    // Element offset in `data` of every index position, split as outer (axes before `axis`) + axis + inner (axes
    // after it): the outer and inner parts are tabulated once, so no position is decomposed one by one.
    let offsets = |dims: &[usize], st: &[usize]| -> Vec<usize> {
        let n: usize = dims.iter().product();
        let ist = strides(dims);
        (0..n)
            .map(|lin| {
                let mut rem = lin;
                dims.iter().enumerate().fold(0, |t, (a, _)| {
                    let q = rem / ist[a];
                    rem %= ist[a];
                    t + q * st[a]
                })
            })
            .collect()
    };
    let outer = offsets(&is[..axis], &dst[..axis]);
    let inner = offsets(&is[axis + 1..], &dst[axis + 1..]);
    let line = is[axis];
    let check = |raw: i64| -> Result<usize, OnnxError> {
        let j = if raw < 0 { raw + dim } else { raw };
        if !(0..dim).contains(&j) {
            return Err(ctx.err(format!("index {raw} out of range for axis {axis} of size {dim}")));
        }
        Ok(j as usize * dst[axis])
    };
    #[allow(clippy::too_many_arguments)]
    fn scatter<T: Copy + Send + Sync>(
        mut out: Vec<T>,
        u: &[T],
        id: &[i64],
        outer: &[usize],
        inner: &[usize],
        line: usize,
        block: Option<usize>,
        check: &(dyn Fn(i64) -> Result<usize, OnnxError> + Sync),
    ) -> Result<Vec<T>, OnnxError> {
        let per_outer = line * inner.len();
        let run = |o: usize, dst: &mut [T], shift: usize| -> Result<(), OnnxError> {
            let (ids, ups) = (&id[o * per_outer..][..per_outer], &u[o * per_outer..][..per_outer]);
            for j in 0..line {
                let (ids, ups) =
                    (&ids[j * inner.len()..][..inner.len()], &ups[j * inner.len()..][..inner.len()]);
                for ((&raw, &v), &off) in ids.iter().zip(ups).zip(inner) {
                    dst[outer[o] - shift + check(raw)? + off] = v;
                }
            }
            Ok(())
        };
        match block {
            // The outer axes of indices and data agree: outer slice `o` writes only block `o` of the output.
            Some(b) if b > 0 => {
                out.par_chunks_mut(b).enumerate().try_for_each(|(o, dst)| run(o, dst, o * b))?
            }
            _ => (0..outer.len()).try_for_each(|o| run(o, &mut out, 0))?,
        }
        Ok(out)
    }
    let block = (is[..axis] == ds[..axis]).then(|| ds[axis..].iter().product::<usize>());
    let (dt, ut) = (data.type_name(), updates.type_name());
    Ok(match (data, updates) {
        (Tensor::F32 { data: d, .. }, Tensor::F32 { data: u, .. }) => {
            Tensor::F32 { shape: ds, data: scatter(d, u, id, &outer, &inner, line, block, &check)? }
        }
        (Tensor::I64 { data: d, .. }, Tensor::I64 { data: u, .. }) => {
            Tensor::I64 { shape: ds, data: scatter(d, u, id, &outer, &inner, line, block, &check)? }
        }
        _ => return Err(ctx.err(format!("data is {dt} but updates are {ut}"))),
    })
}
