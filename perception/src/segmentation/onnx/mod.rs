//! A small, exact ONNX interpreter in pure Rust for the operators the segmentation networks use
//! ([`ops::SUPPORTED_OPS`]): the model file is decoded with prost ([`proto`]), initializers and `Constant`
//! nodes become tensors once at load, and [`OnnxModel::run`] evaluates the nodes in file order (ONNX requires
//! topological order), returning every intermediate to the model's buffer pool after its last use.
//! Convolutions are Winograd F(2x2, 3x3) (stride-1 3x3 kernels on 16+ channels) or im2col, each with GEMMs
//! (`matrixmultiply`) over bands of output rows in parallel (rayon).
//!
//! Anything outside the supported subset (another operator, an attribute value not implemented, external
//! tensor data, a type other than float32 / int64 / int32) is an error naming the node, never an
//! approximation.

pub mod ops;
mod pool;
pub mod proto;
mod tensor;

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

pub use pool::BufferPool;
use prost::Message;
pub use tensor::Tensor;

/// Errors of loading or running an ONNX model.
#[derive(Debug, thiserror::Error)]
pub enum OnnxError {
    /// The file could not be read.
    #[error("{path}: cannot read the model file: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The bytes are not an ONNX model.
    #[error("{path}: not an ONNX model (protobuf decoding failed: {message})")]
    Decode {
        /// The file (or `<bytes>`).
        path: PathBuf,
        /// Decoder message.
        message: String,
    },
    /// Something this interpreter does not implement.
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// The graph is inconsistent (missing value, wrong type or shape).
    #[error("graph: {0}")]
    Graph(String),
}

/// A node attribute.
#[derive(Clone, Debug, PartialEq)]
pub enum Attribute {
    /// `f`.
    Float(f32),
    /// `i`.
    Int(i64),
    /// `s` (UTF-8).
    Str(String),
    /// `t`.
    Tensor(Tensor),
    /// `floats`.
    Floats(Vec<f32>),
    /// `ints`.
    Ints(Vec<i64>),
}

/// One graph node, attributes decoded.
#[derive(Clone, Debug)]
struct Node {
    op: String,
    /// A `Relu` that consumed this node's only output was folded into it (Conv only).
    fused_relu: bool,
    name: String,
    inputs: Vec<String>,
    outputs: Vec<String>,
    attrs: HashMap<String, Attribute>,
}

/// A graph input or output: name, element type code (`TensorProto.DataType`) and dimensions (`None` for a
/// symbolic one).
#[derive(Clone, Debug, PartialEq)]
pub struct ValueInfo {
    /// Value name.
    pub name: String,
    /// Element type code (1 = float32).
    pub elem_type: i32,
    /// Dimensions; `None` where the file gives a symbolic or no size.
    pub dims: Vec<Option<usize>>,
}

/// A loaded ONNX model.
#[derive(Clone, Debug)]
pub struct OnnxModel {
    /// Where it was loaded from (`<bytes>` for [`OnnxModel::from_bytes`]).
    pub path: PathBuf,
    /// Graph inputs that are not initializers.
    pub inputs: Vec<ValueInfo>,
    /// Graph outputs.
    pub outputs: Vec<ValueInfo>,
    /// `metadata_props`, key to value.
    pub metadata: HashMap<String, String>,
    /// Default-domain opset version.
    pub opset: i64,
    constants: HashMap<String, Tensor>,
    nodes: Vec<Node>,
    /// For each node, the values whose last use it is (freed after it runs).
    frees: Vec<Vec<String>>,
    /// Buffers of freed intermediates, reused by later nodes and runs.
    pool: PoolCell,
}

/// The model's buffer pool; a clone of the model starts with an empty one.
#[derive(Debug, Default)]
struct PoolCell(BufferPool);

impl Clone for PoolCell {
    fn clone(&self) -> Self {
        Self::default()
    }
}

fn tensor_from_proto(t: &proto::TensorProto, what: &str) -> Result<Tensor, OnnxError> {
    if !t.external_data.is_empty() || t.data_location.unwrap_or(0) != 0 {
        return Err(OnnxError::Unsupported(format!(
            "tensor {what} stores its data in an external file; export the model as one file"
        )));
    }
    let dims: Vec<usize> = t
        .dims
        .iter()
        .map(|&d| {
            usize::try_from(d).map_err(|_| OnnxError::Graph(format!("tensor {what}: negative dimension {d}")))
        })
        .collect::<Result<_, _>>()?;
    let n: usize = dims.iter().product();
    let raw = t.raw_data.as_deref().filter(|r| !r.is_empty());
    let bad_len = |got: usize| OnnxError::Graph(format!("tensor {what}: {got} values for shape {dims:?}"));
    match t.data_type.unwrap_or(0) {
        proto::data_type::FLOAT => {
            let data: Vec<f32> = match raw {
                Some(r) => r.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect(),
                None => t.float_data.clone(),
            };
            if data.len() != n {
                return Err(bad_len(data.len()));
            }
            Ok(Tensor::F32 { shape: dims, data })
        }
        proto::data_type::INT64 => {
            let data: Vec<i64> = match raw {
                Some(r) => {
                    r.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().expect("8 bytes"))).collect()
                }
                None => t.int64_data.clone(),
            };
            if data.len() != n {
                return Err(bad_len(data.len()));
            }
            Ok(Tensor::I64 { shape: dims, data })
        }
        proto::data_type::INT32 => {
            let data: Vec<i64> = match raw {
                Some(r) => r
                    .chunks_exact(4)
                    .map(|c| i32::from_le_bytes(c.try_into().expect("4 bytes")) as i64)
                    .collect(),
                None => t.int32_data.iter().map(|&v| v as i64).collect(),
            };
            if data.len() != n {
                return Err(bad_len(data.len()));
            }
            Ok(Tensor::I64 { shape: dims, data })
        }
        other => Err(OnnxError::Unsupported(format!(
            "tensor {what}: element type {other} (only float32, int64, int32)"
        ))),
    }
}

fn attribute_from_proto(
    a: &proto::AttributeProto,
    node: &str,
) -> Result<Option<(String, Attribute)>, OnnxError> {
    use proto::attribute_type as t;
    let name = a.name.clone().unwrap_or_default();
    let v = match a.r#type.unwrap_or(0) {
        t::FLOAT => Attribute::Float(a.f.unwrap_or(0.0)),
        t::INT => Attribute::Int(a.i.unwrap_or(0)),
        t::STRING => Attribute::Str(String::from_utf8_lossy(a.s.as_deref().unwrap_or_default()).into_owned()),
        t::TENSOR => Attribute::Tensor(tensor_from_proto(
            a.t.as_ref()
                .ok_or_else(|| OnnxError::Graph(format!("node `{node}` attribute {name}: no tensor")))?,
            &format!("attribute {name} of node `{node}`"),
        )?),
        t::FLOATS => Attribute::Floats(a.floats.clone()),
        t::INTS => Attribute::Ints(a.ints.clone()),
        // Graph, sparse and type attributes are not used by the supported operators.
        _ => return Ok(None),
    };
    Ok(Some((name, v)))
}

fn value_info(v: &proto::ValueInfoProto) -> ValueInfo {
    let tt = v.r#type.as_ref().and_then(|t| t.tensor_type.as_ref());
    ValueInfo {
        name: v.name.clone().unwrap_or_default(),
        elem_type: tt.and_then(|t| t.elem_type).unwrap_or(0),
        dims: tt
            .and_then(|t| t.shape.as_ref())
            .map(|s| s.dim.iter().map(|d| d.dim_value.and_then(|x| usize::try_from(x).ok())).collect())
            .unwrap_or_default(),
    }
}

/// Folds each `Relu` whose input is a `Conv` output read by nothing else into that `Conv` (same numbers:
/// the convolution applies max(0, .) as it writes its output).
fn fuse_conv_relu(nodes: &mut Vec<Node>, graph_outputs: HashSet<&str>) {
    let mut readers: HashMap<String, usize> = HashMap::new();
    for n in nodes.iter() {
        for i in &n.inputs {
            *readers.entry(i.clone()).or_default() += 1;
        }
    }
    let producer: HashMap<String, usize> = nodes
        .iter()
        .enumerate()
        .filter(|(_, n)| n.op == "Conv")
        .map(|(i, n)| (n.outputs[0].clone(), i))
        .collect();
    let mut drop = vec![false; nodes.len()];
    for j in 0..nodes.len() {
        if nodes[j].op != "Relu" || nodes[j].inputs.len() != 1 {
            continue;
        }
        let x = nodes[j].inputs[0].clone();
        if let Some(&i) = producer.get(&x) {
            if readers.get(&x) == Some(&1)
                && !graph_outputs.contains(x.as_str())
                && nodes[i].outputs.len() == 1
            {
                nodes[i].outputs = nodes[j].outputs.clone();
                nodes[i].fused_relu = true;
                drop[j] = true;
            }
        }
    }
    let mut k = 0;
    nodes.retain(|_| {
        k += 1;
        !drop[k - 1]
    });
}

impl OnnxModel {
    /// Reads and decodes a model file.
    ///
    /// # Errors
    /// [`OnnxError::Read`] / [`OnnxError::Decode`] naming the file, or an unsupported / inconsistent graph.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, OnnxError> {
        let path = path.as_ref();
        let bytes =
            std::fs::read(path).map_err(|source| OnnxError::Read { path: path.to_path_buf(), source })?;
        Self::from_bytes(&bytes, path)
    }

    /// Decodes a model from its bytes; `path` is only used in messages.
    ///
    /// # Errors
    /// As [`OnnxModel::load`].
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, OnnxError> {
        let decode_err = |message: String| OnnxError::Decode { path: path.to_path_buf(), message };
        let m = proto::ModelProto::decode(bytes).map_err(|e| decode_err(e.to_string()))?;
        let g = m.graph.as_ref().ok_or_else(|| decode_err("the file has no graph".into()))?;
        if g.node.is_empty() {
            return Err(decode_err("the graph has no nodes".into()));
        }
        let opset = m
            .opset_import
            .iter()
            .find(|o| o.domain.as_deref().unwrap_or("").is_empty() || o.domain.as_deref() == Some("ai.onnx"))
            .and_then(|o| o.version)
            .unwrap_or(0);
        let mut constants = HashMap::new();
        for t in &g.initializer {
            let name = t.name.clone().unwrap_or_default();
            constants.insert(name.clone(), tensor_from_proto(t, &name)?);
        }
        let mut nodes = Vec::new();
        for n in &g.node {
            let op = n.op_type.clone().unwrap_or_default();
            let name = n.name.clone().unwrap_or_default();
            let domain = n.domain.as_deref().unwrap_or("");
            if !(domain.is_empty() || domain == "ai.onnx") {
                return Err(OnnxError::Unsupported(format!("operator {domain}::{op} (node `{name}`)")));
            }
            if !ops::SUPPORTED_OPS.contains(&op.as_str()) {
                return Err(OnnxError::Unsupported(format!(
                    "operator {op} (node `{name}`) in {}; this interpreter runs {}",
                    path.display(),
                    ops::SUPPORTED_OPS.join(", ")
                )));
            }
            let mut attrs = HashMap::new();
            for a in &n.attribute {
                if let Some((k, v)) = attribute_from_proto(a, &name)? {
                    attrs.insert(k, v);
                }
            }
            let node = Node {
                op,
                fused_relu: false,
                name,
                inputs: n.input.clone(),
                outputs: n.output.clone(),
                attrs,
            };
            if node.op == "Constant" {
                let pool = BufferPool::default();
                let ctx = ops::NodeCtx {
                    op: &node.op,
                    name: &node.name,
                    attrs: &node.attrs,
                    fused_relu: false,
                    pool: &pool,
                };
                let t = ops::run(&ctx, &[], 1)?.remove(0);
                if let Some(o) = node.outputs.first() {
                    constants.insert(o.clone(), t);
                }
                continue;
            }
            nodes.push(node);
        }
        fuse_conv_relu(&mut nodes, g.output.iter().filter_map(|o| o.name.as_deref()).collect());
        let inputs: Vec<ValueInfo> =
            g.input.iter().map(value_info).filter(|v| !constants.contains_key(&v.name)).collect();
        let outputs: Vec<ValueInfo> = g.output.iter().map(value_info).collect();
        // Check that every node input is produced before it is used, and find each value's last use.
        let mut known: HashSet<&str> = inputs.iter().map(|v| v.name.as_str()).collect();
        known.extend(constants.keys().map(String::as_str));
        let mut last_use: HashMap<&str, usize> = HashMap::new();
        for (i, n) in nodes.iter().enumerate() {
            for inp in n.inputs.iter().filter(|s| !s.is_empty()) {
                if !known.contains(inp.as_str()) {
                    return Err(OnnxError::Graph(format!(
                        "{}: node `{}` ({}) reads `{inp}` before anything produces it",
                        path.display(),
                        n.name,
                        n.op
                    )));
                }
                last_use.insert(inp, i);
            }
            known.extend(n.outputs.iter().map(String::as_str));
        }
        for o in &outputs {
            if !known.contains(o.name.as_str()) {
                return Err(OnnxError::Graph(format!(
                    "{}: graph output `{}` is never produced",
                    path.display(),
                    o.name
                )));
            }
        }
        let keep: HashSet<&str> = outputs.iter().map(|o| o.name.as_str()).collect();
        let mut frees = vec![Vec::new(); nodes.len()];
        for (v, i) in last_use {
            if !keep.contains(v) && !constants.contains_key(v) {
                frees[i].push(v.to_string());
            }
        }
        let metadata = m
            .metadata_props
            .iter()
            .map(|e| (e.key.clone().unwrap_or_default(), e.value.clone().unwrap_or_default()))
            .collect();
        Ok(Self {
            path: path.to_path_buf(),
            inputs,
            outputs,
            metadata,
            opset,
            constants,
            nodes,
            frees,
            pool: PoolCell::default(),
        })
    }

    /// Evaluates the graph on `inputs` (name, tensor) and returns the graph outputs in order.
    ///
    /// # Errors
    /// [`OnnxError::Graph`] for a missing input or an operator failing on the given shapes.
    pub fn run(&self, inputs: Vec<(String, Tensor)>) -> Result<Vec<Tensor>, OnnxError> {
        let mut values: HashMap<String, Tensor> = inputs.into_iter().collect();
        for i in &self.inputs {
            if !values.contains_key(&i.name) {
                return Err(OnnxError::Graph(format!(
                    "{}: input `{}` not given",
                    self.path.display(),
                    i.name
                )));
            }
        }
        let profile = std::env::var_os("ONNX_PROFILE").is_some();
        for (k, n) in self.nodes.iter().enumerate() {
            let t0 = profile.then(std::time::Instant::now);
            let pool = &self.pool.0;
            let ctx =
                ops::NodeCtx { op: &n.op, name: &n.name, attrs: &n.attrs, fused_relu: n.fused_relu, pool };
            // A Reshape or ScatterElements of a value used for the last time takes its buffer instead of
            // copying it.
            let owned = (matches!(n.op.as_str(), "Reshape" | "ScatterElements")
                && self.frees[k].iter().any(|v| Some(v) == n.inputs.first()))
            .then(|| values.remove(&n.inputs[0]))
            .flatten();
            let get = |i: usize| {
                let s = n.inputs.get(i).filter(|s| !s.is_empty())?;
                values.get(s).or_else(|| self.constants.get(s))
            };
            let outs = match (owned, n.op.as_str()) {
                (Some(x), "Reshape") => {
                    vec![ops::reshape_owned(&ctx, x, get(1).ok_or_else(|| ctx.err("missing input 1"))?)?]
                }
                (Some(x), _) => {
                    let (idx, upd) = (get(1), get(2));
                    let missing = |i: usize| ctx.err(format!("missing input {i}"));
                    vec![ops::scatter_elements_owned(
                        &ctx,
                        x,
                        idx.ok_or_else(|| missing(1))?,
                        upd.ok_or_else(|| missing(2))?,
                    )?]
                }
                (None, _) => {
                    let args: Vec<Option<&Tensor>> = (0..n.inputs.len()).map(get).collect();
                    ops::run(&ctx, &args, n.outputs.len())?
                }
            };
            for (name, t) in n.outputs.iter().zip(outs) {
                if name.is_empty() {
                    pool.recycle(t);
                } else {
                    values.insert(name.clone(), t);
                }
            }
            for v in &self.frees[k] {
                if let Some(t) = values.remove(v) {
                    pool.recycle(t);
                }
            }
            if let Some(t0) = t0 {
                eprintln!(
                    "onnx profile: {:>16} {:>40} {:8.3} ms",
                    n.op,
                    n.name,
                    t0.elapsed().as_secs_f64() * 1e3
                );
            }
        }
        let outs = self
            .outputs
            .iter()
            .map(|o| {
                values
                    .remove(&o.name)
                    .or_else(|| self.constants.get(&o.name).cloned())
                    .ok_or_else(|| OnnxError::Graph(format!("output `{}` was not computed", o.name)))
            })
            .collect();
        // Values nothing read (e.g. the pooled values of an indices-only MaxPool) go back to the pool too.
        values.into_values().for_each(|t| self.pool.0.recycle(t));
        outs
    }

    /// Number of parameters (elements of float initializers).
    pub fn num_parameters(&self) -> usize {
        self.constants.values().filter(|t| matches!(t, Tensor::F32 { .. })).map(Tensor::len).sum()
    }
}
