//! The operators the interpreter implements, each exactly as the ONNX operator specification defines it
//! (for the attribute values named in each operator's docs; others are errors, never approximations).

mod conv;
mod elementwise;
mod pool;
mod scatter;
mod shape_ops;
mod winograd;

pub(crate) use scatter::scatter_elements_owned;
pub(crate) use shape_ops::reshape_owned;

use std::collections::HashMap;

use super::{Attribute, BufferPool, OnnxError, Tensor};

/// Operators this interpreter runs.
pub const SUPPORTED_OPS: &[&str] = &[
    "Add",
    "BatchNormalization",
    "Concat",
    "Constant",
    "ConstantOfShape",
    "Conv",
    "Identity",
    "MaxPool",
    "Mul",
    "Relu",
    "Reshape",
    "ScatterElements",
    "Shape",
    "Slice",
    "Sub",
];

/// A node's identity and attributes, for running it and for error messages.
pub struct NodeCtx<'a> {
    /// Operator type.
    pub op: &'a str,
    /// Node name (may be empty).
    pub name: &'a str,
    /// Attributes by name.
    pub attrs: &'a HashMap<String, Attribute>,
    /// Apply max(0, .) to the output (a folded `Relu`; `Conv` only).
    pub fused_relu: bool,
    /// Where output buffers come from.
    pub pool: &'a BufferPool,
}

impl NodeCtx<'_> {
    /// "`Op` node `name`".
    pub fn label(&self) -> String {
        format!("{} node `{}`", self.op, self.name)
    }

    /// "`Op` node `name` input `what`".
    pub fn what(&self, what: &str) -> String {
        format!("{} input {what}", self.label())
    }

    /// A graph error about this node.
    pub fn err(&self, msg: impl std::fmt::Display) -> OnnxError {
        OnnxError::Graph(format!("{}: {msg}", self.label()))
    }

    /// An integer attribute.
    pub fn attr_int(&self, name: &str) -> Option<i64> {
        match self.attrs.get(name) {
            Some(Attribute::Int(v)) => Some(*v),
            _ => None,
        }
    }

    /// A float attribute.
    pub fn attr_float(&self, name: &str) -> Option<f32> {
        match self.attrs.get(name) {
            Some(Attribute::Float(v)) => Some(*v),
            _ => None,
        }
    }

    /// A string attribute.
    pub fn attr_str(&self, name: &str) -> Option<&str> {
        match self.attrs.get(name) {
            Some(Attribute::Str(v)) => Some(v),
            _ => None,
        }
    }

    /// A tensor attribute.
    pub fn attr_tensor(&self, name: &str) -> Option<&Tensor> {
        match self.attrs.get(name) {
            Some(Attribute::Tensor(t)) => Some(t),
            _ => None,
        }
    }
}

/// A list-of-ints attribute as non-negative sizes, or `default`.
pub(crate) fn attr_ints(ctx: &NodeCtx, name: &str, default: &[usize]) -> Result<Vec<usize>, OnnxError> {
    match ctx.attrs.get(name) {
        None => Ok(default.to_vec()),
        Some(Attribute::Ints(v)) => v
            .iter()
            .map(|&x| {
                usize::try_from(x).map_err(|_| ctx.err(format!("attribute {name} has a negative value {x}")))
            })
            .collect(),
        Some(_) => Err(ctx.err(format!("attribute {name} must be a list of ints"))),
    }
}

fn input<'a>(ctx: &NodeCtx, inputs: &[Option<&'a Tensor>], i: usize) -> Result<&'a Tensor, OnnxError> {
    inputs.get(i).copied().flatten().ok_or_else(|| ctx.err(format!("missing input {i}")))
}

/// Runs one node on its inputs (`None` for an omitted optional input); returns its outputs in order
/// (`n_outputs` of them at most: an operator with an optional second output computes it only when asked).
pub fn run(ctx: &NodeCtx, inputs: &[Option<&Tensor>], n_outputs: usize) -> Result<Vec<Tensor>, OnnxError> {
    let x = |i| input(ctx, inputs, i);
    let opt = |i: usize| inputs.get(i).copied().flatten();
    Ok(match ctx.op {
        "Conv" => vec![conv::conv(ctx, x(0)?, x(1)?, opt(2))?],
        "Relu" => vec![elementwise::relu(ctx, x(0)?)?],
        "Add" | "Sub" | "Mul" => vec![elementwise::binary(ctx, x(0)?, x(1)?)?],
        "BatchNormalization" => vec![elementwise::batch_norm(ctx, x(0)?, x(1)?, x(2)?, x(3)?, x(4)?)?],
        "MaxPool" => pool::max_pool(ctx, x(0)?, n_outputs >= 2)?,
        "ScatterElements" => vec![scatter::scatter_elements(ctx, x(0)?, x(1)?, x(2)?)?],
        "Shape" => vec![shape_ops::shape(ctx, x(0)?)?],
        "Reshape" => vec![shape_ops::reshape(ctx, x(0)?, x(1)?)?],
        "Concat" => {
            let all: Result<Vec<&Tensor>, _> = (0..inputs.len()).map(x).collect();
            vec![shape_ops::concat(ctx, &all?)?]
        }
        "Slice" => vec![shape_ops::slice(ctx, x(0)?, x(1)?, x(2)?, opt(3), opt(4))?],
        "ConstantOfShape" => vec![shape_ops::constant_of_shape(ctx, x(0)?)?],
        "Constant" => vec![shape_ops::constant(ctx)?],
        "Identity" => vec![x(0)?.clone()],
        other => {
            return Err(OnnxError::Unsupported(format!(
                "operator {other} (node `{}`); this interpreter runs {}",
                ctx.name,
                SUPPORTED_OPS.join(", ")
            )))
        }
    })
}

#[cfg(test)]
mod tests;
