//! Dense row-major tensors of the two element types the segmentation graphs use.

use super::OnnxError;

/// A dense, row-major (C order) tensor.
#[derive(Clone, Debug, PartialEq)]
pub enum Tensor {
    /// 32-bit floats.
    F32 {
        /// Dimensions.
        shape: Vec<usize>,
        /// `shape.iter().product()` values.
        data: Vec<f32>,
    },
    /// 64-bit integers (shapes, indices).
    I64 {
        /// Dimensions.
        shape: Vec<usize>,
        /// `shape.iter().product()` values.
        data: Vec<i64>,
    },
}

impl Tensor {
    /// The dimensions.
    pub fn shape(&self) -> &[usize] {
        match self {
            Tensor::F32 { shape, .. } | Tensor::I64 { shape, .. } => shape,
        }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.shape().iter().product()
    }

    /// True for a tensor with no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Element type name, as in error messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Tensor::F32 { .. } => "float32",
            Tensor::I64 { .. } => "int64",
        }
    }

    /// The float data, or an error naming `what`.
    pub fn f32(&self, what: &str) -> Result<(&[usize], &[f32]), OnnxError> {
        match self {
            Tensor::F32 { shape, data } => Ok((shape, data)),
            _ => {
                Err(OnnxError::Graph(format!("{what}: expected a float32 tensor, got {}", self.type_name())))
            }
        }
    }

    /// The integer data, or an error naming `what`.
    pub fn i64(&self, what: &str) -> Result<(&[usize], &[i64]), OnnxError> {
        match self {
            Tensor::I64 { shape, data } => Ok((shape, data)),
            _ => Err(OnnxError::Graph(format!("{what}: expected an int64 tensor, got {}", self.type_name()))),
        }
    }

    /// The same data with another shape of equal size.
    pub fn reshaped(self, new_shape: Vec<usize>) -> Tensor {
        debug_assert_eq!(new_shape.iter().product::<usize>(), self.len());
        match self {
            Tensor::F32 { data, .. } => Tensor::F32 { shape: new_shape, data },
            Tensor::I64 { data, .. } => Tensor::I64 { shape: new_shape, data },
        }
    }
}

/// Row-major strides of `shape`.
pub fn strides(shape: &[usize]) -> Vec<usize> {
    let mut s = vec![1; shape.len()];
    for i in (0..shape.len().saturating_sub(1)).rev() {
        s[i] = s[i + 1] * shape[i + 1];
    }
    s
}
