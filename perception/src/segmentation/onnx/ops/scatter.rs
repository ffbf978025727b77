//! `ScatterElements` (reduction `none`): SegNet's max-unpooling as exported from PyTorch.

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
    let ist = strides(is);
    let dim = ds[axis] as i64;
    // Target element of each index position.
    let mut targets = Vec::with_capacity(id.len());
    for (lin, &raw) in id.iter().enumerate() {
        let j = if raw < 0 { raw + dim } else { raw };
        if !(0..dim).contains(&j) {
            return Err(ctx.err(format!("index {raw} out of range for axis {axis} of size {dim}")));
        }
        let mut rem = lin;
        let mut t = 0;
        for ax in 0..ds.len() {
            let q = rem / ist[ax];
            rem %= ist[ax];
            t += if ax == axis { j as usize } else { q } * dst[ax];
        }
        targets.push(t);
    }
    Ok(match (data, updates) {
        (Tensor::F32 { data: d, .. }, Tensor::F32 { data: u, .. }) => {
            let mut out = d.clone();
            for (&t, &v) in targets.iter().zip(u) {
                out[t] = v;
            }
            Tensor::F32 { shape: ds, data: out }
        }
        (Tensor::I64 { data: d, .. }, Tensor::I64 { data: u, .. }) => {
            let mut out = d.clone();
            for (&t, &v) in targets.iter().zip(u) {
                out[t] = v;
            }
            Tensor::I64 { shape: ds, data: out }
        }
        _ => {
            return Err(ctx.err(format!(
                "data is {} but updates are {}",
                data.type_name(),
                updates.type_name()
            )))
        }
    })
}
