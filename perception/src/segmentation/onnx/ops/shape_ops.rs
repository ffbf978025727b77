//! Shape arithmetic and data movement: `Shape`, `Reshape`, `Concat`, `Slice`, `Constant`, `ConstantOfShape`.

use super::NodeCtx;
use crate::segmentation::onnx::tensor::strides;
use crate::segmentation::onnx::{Attribute, OnnxError, Tensor};

/// `Shape` (with the opset-15 `start` / `end` attributes).
pub fn shape(ctx: &NodeCtx, x: &Tensor) -> Result<Tensor, OnnxError> {
    let s = x.shape();
    let r = s.len() as i64;
    let clamp = |v: i64| (if v < 0 { v + r } else { v }).clamp(0, r) as usize;
    let start = clamp(ctx.attr_int("start").unwrap_or(0));
    let end = clamp(ctx.attr_int("end").unwrap_or(r));
    let dims: Vec<i64> = s[start..end.max(start)].iter().map(|&d| d as i64).collect();
    Ok(Tensor::I64 { shape: vec![dims.len()], data: dims })
}

/// `Reshape` (`allowzero` 0: a 0 copies the input dimension; one -1 is inferred).
pub fn reshape(ctx: &NodeCtx, x: &Tensor, shape: &Tensor) -> Result<Tensor, OnnxError> {
    reshape_owned(ctx, x.clone(), shape)
}

/// [`reshape`] of a tensor the caller gives up (no copy).
pub fn reshape_owned(ctx: &NodeCtx, x: Tensor, shape: &Tensor) -> Result<Tensor, OnnxError> {
    if ctx.attr_int("allowzero").unwrap_or(0) != 0 {
        return Err(ctx.err("allowzero = 1 is not supported"));
    }
    let (_, want) = shape.i64(&ctx.what("shape"))?;
    let xs = x.shape();
    let mut out = Vec::with_capacity(want.len());
    let mut infer = None;
    for (i, &d) in want.iter().enumerate() {
        match d {
            -1 if infer.is_none() => {
                infer = Some(i);
                out.push(1);
            }
            0 => out.push(
                *xs.get(i).ok_or_else(|| ctx.err(format!("0 at axis {i} beyond input rank {}", xs.len())))?,
            ),
            d if d > 0 => out.push(d as usize),
            _ => return Err(ctx.err(format!("bad target shape {want:?}"))),
        }
    }
    let known: usize = out.iter().product();
    if let Some(i) = infer {
        if known == 0 || !x.len().is_multiple_of(known) {
            return Err(ctx.err(format!("cannot reshape {xs:?} to {want:?}")));
        }
        out[i] = x.len() / known;
    }
    if out.iter().product::<usize>() != x.len() {
        return Err(ctx.err(format!("cannot reshape {xs:?} ({} elements) to {want:?}", x.len())));
    }
    Ok(x.reshaped(out))
}

/// `Concat` along `axis` (negative counts from the end); all inputs of one type.
pub fn concat(ctx: &NodeCtx, xs: &[&Tensor]) -> Result<Tensor, OnnxError> {
    let first = xs.first().ok_or_else(|| ctx.err("no inputs"))?;
    let r = first.shape().len() as i64;
    let axis = ctx.attr_int("axis").ok_or_else(|| ctx.err("missing attribute axis"))?;
    if axis < -r || axis >= r {
        return Err(ctx.err(format!("axis {axis} out of range for rank {r}")));
    }
    let axis = axis.rem_euclid(r) as usize;
    let mut out_shape = first.shape().to_vec();
    out_shape[axis] = 0;
    for x in xs {
        let s = x.shape();
        if s.len() != first.shape().len()
            || s.iter().enumerate().any(|(i, &d)| i != axis && d != first.shape()[i])
        {
            return Err(
                ctx.err(format!("shapes {:?} and {s:?} do not concatenate on axis {axis}", first.shape()))
            );
        }
        out_shape[axis] += s[axis];
    }
    let outer: usize = out_shape[..axis].iter().product();
    macro_rules! cat {
        ($variant:ident, $getter:ident) => {{
            let mut data = Vec::with_capacity(out_shape.iter().product());
            let parts: Result<Vec<_>, _> = xs.iter().map(|x| x.$getter(&ctx.what("inputs"))).collect();
            let parts = parts?;
            for o in 0..outer {
                for (s, d) in &parts {
                    let block: usize = s[axis..].iter().product();
                    data.extend_from_slice(&d[o * block..(o + 1) * block]);
                }
            }
            Tensor::$variant { shape: out_shape, data }
        }};
    }
    Ok(match first {
        Tensor::F32 { .. } => cat!(F32, f32),
        Tensor::I64 { .. } => cat!(I64, i64),
    })
}

/// `Slice` (opset 10+: starts, ends, optional axes and steps as inputs), numpy clamping rules.
pub fn slice(
    ctx: &NodeCtx,
    x: &Tensor,
    starts: &Tensor,
    ends: &Tensor,
    axes: Option<&Tensor>,
    steps: Option<&Tensor>,
) -> Result<Tensor, OnnxError> {
    let xs = x.shape().to_vec();
    let r = xs.len() as i64;
    let (_, st) = starts.i64(&ctx.what("starts"))?;
    let (_, en) = ends.i64(&ctx.what("ends"))?;
    let ax: Vec<i64> = match axes {
        Some(a) => a.i64(&ctx.what("axes"))?.1.to_vec(),
        None => (0..st.len() as i64).collect(),
    };
    let sp: Vec<i64> = match steps {
        Some(s) => s.i64(&ctx.what("steps"))?.1.to_vec(),
        None => vec![1; st.len()],
    };
    if en.len() != st.len() || ax.len() != st.len() || sp.len() != st.len() {
        return Err(ctx.err("starts, ends, axes and steps differ in length"));
    }
    // Per axis: first index, step, count.
    let mut plan: Vec<(i64, i64, usize)> = xs.iter().map(|&d| (0, 1, d)).collect();
    for i in 0..st.len() {
        let a = ax[i];
        if a < -r || a >= r {
            return Err(ctx.err(format!("axis {a} out of range for rank {r}")));
        }
        let a = a.rem_euclid(r) as usize;
        let d = xs[a] as i64;
        let step = sp[i];
        if step == 0 {
            return Err(ctx.err("step 0"));
        }
        let fix = |v: i64| if v < 0 { v + d } else { v };
        let (s, e) = if step > 0 {
            (fix(st[i]).clamp(0, d), fix(en[i]).clamp(0, d))
        } else {
            (fix(st[i]).clamp(-1, d - 1), fix(en[i]).clamp(-1, d - 1))
        };
        let span = if step > 0 { (e - s).max(0) + step - 1 } else { (s - e).max(0) - step - 1 };
        let count = span / step.abs();
        plan[a] = (s, step, count.max(0) as usize);
    }
    let out_shape: Vec<usize> = plan.iter().map(|p| p.2).collect();
    let n: usize = out_shape.iter().product();
    let ist = strides(&xs);
    let ost = strides(&out_shape);
    let src: Vec<usize> = (0..n)
        .map(|lin| {
            let mut rem = lin;
            let mut idx = 0i64;
            for a in 0..xs.len() {
                let q = (rem / ost[a]) as i64;
                rem %= ost[a];
                idx += (plan[a].0 + q * plan[a].1) * ist[a] as i64;
            }
            idx as usize
        })
        .collect();
    Ok(match x {
        Tensor::F32 { data, .. } => {
            Tensor::F32 { shape: out_shape, data: src.iter().map(|&i| data[i]).collect() }
        }
        Tensor::I64 { data, .. } => {
            Tensor::I64 { shape: out_shape, data: src.iter().map(|&i| data[i]).collect() }
        }
    })
}

/// `ConstantOfShape`: a tensor of the given shape filled with the one-element `value` (default float 0).
pub fn constant_of_shape(ctx: &NodeCtx, shape: &Tensor) -> Result<Tensor, OnnxError> {
    let (_, dims) = shape.i64(&ctx.what("input"))?;
    if dims.iter().any(|&d| d < 0) {
        return Err(ctx.err(format!("negative dimension in {dims:?}")));
    }
    let shape: Vec<usize> = dims.iter().map(|&d| d as usize).collect();
    let n = shape.iter().product();
    Ok(match ctx.attr_tensor("value") {
        None => Tensor::F32 { shape, data: ctx.pool.f32s(n, 0.0) },
        Some(Tensor::F32 { data, .. }) if data.len() == 1 => {
            Tensor::F32 { shape, data: ctx.pool.f32s(n, data[0]) }
        }
        Some(Tensor::I64 { data, .. }) if data.len() == 1 => {
            Tensor::I64 { shape, data: ctx.pool.i64s(n, data[0]) }
        }
        Some(_) => return Err(ctx.err("value must hold exactly one element")),
    })
}

/// `Constant` (`value`, `value_float(s)` or `value_int(s)`).
pub fn constant(ctx: &NodeCtx) -> Result<Tensor, OnnxError> {
    if let Some(t) = ctx.attr_tensor("value") {
        return Ok(t.clone());
    }
    Ok(
        match (
            ctx.attrs.get("value_float"),
            ctx.attrs.get("value_floats"),
            ctx.attrs.get("value_int"),
            ctx.attrs.get("value_ints"),
        ) {
            (Some(Attribute::Float(v)), ..) => Tensor::F32 { shape: vec![], data: vec![*v] },
            (_, Some(Attribute::Floats(v)), ..) => Tensor::F32 { shape: vec![v.len()], data: v.clone() },
            (_, _, Some(Attribute::Int(v)), _) => Tensor::I64 { shape: vec![], data: vec![*v] },
            (_, _, _, Some(Attribute::Ints(v))) => Tensor::I64 { shape: vec![v.len()], data: v.clone() },
            _ => return Err(ctx.err("no supported value attribute (value, value_float(s), value_int(s))")),
        },
    )
}
