//! Recycled tensor buffers: the interpreter returns every intermediate it frees to its model's pool and the
//! operators take their output buffers from it, so a model run in a loop reuses the same memory instead of
//! asking the allocator for fresh pages each frame (first-touch page faults of multi-megabyte intermediates cost
//! about as much as the pooling and unpooling work itself).

use std::sync::Mutex;

use super::Tensor;

/// Most buffers of each element type kept.
const MAX_KEPT: usize = 64;

/// Free buffers of both element types, taken best-fit by capacity.
#[derive(Debug, Default)]
pub struct BufferPool {
    f32s: Mutex<Vec<Vec<f32>>>,
    i64s: Mutex<Vec<Vec<i64>>>,
}

/// A buffer of `n` elements: all `fill`, or (`fill = None`) whatever a recycled buffer held, for outputs the
/// caller overwrites entirely.
fn take<T: Copy>(free: &Mutex<Vec<Vec<T>>>, n: usize, fill: Option<T>, zero: T) -> Vec<T> {
    let mut free = free.lock().unwrap_or_else(|e| e.into_inner());
    let best = free.iter().enumerate().filter(|(_, v)| v.capacity() >= n).min_by_key(|(_, v)| v.capacity());
    let mut v = match best {
        Some((i, _)) => free.swap_remove(i),
        None => Vec::with_capacity(n),
    };
    drop(free);
    match fill {
        Some(f) => {
            v.clear();
            v.resize(n, f);
        }
        None if v.len() >= n => v.truncate(n),
        None => v.resize(n, zero),
    }
    v
}

fn give<T>(free: &Mutex<Vec<Vec<T>>>, v: Vec<T>) {
    if v.capacity() == 0 {
        return;
    }
    let mut free = free.lock().unwrap_or_else(|e| e.into_inner());
    if free.len() >= MAX_KEPT {
        // Keep the larger buffers: drop the smallest.
        if let Some((i, _)) = free.iter().enumerate().min_by_key(|(_, b)| b.capacity()) {
            if free[i].capacity() < v.capacity() {
                free.swap_remove(i);
            } else {
                return;
            }
        }
    }
    free.push(v);
}

impl BufferPool {
    /// `n` floats, all `fill`.
    pub fn f32s(&self, n: usize, fill: f32) -> Vec<f32> {
        take(&self.f32s, n, Some(fill), 0.0)
    }

    /// `n` integers, all `fill`.
    pub fn i64s(&self, n: usize, fill: i64) -> Vec<i64> {
        take(&self.i64s, n, Some(fill), 0)
    }

    /// `n` floats of unspecified (but initialised) value, for an output the caller writes entirely.
    pub fn f32s_to_overwrite(&self, n: usize) -> Vec<f32> {
        take(&self.f32s, n, None, 0.0)
    }

    /// `n` integers of unspecified value, for an output the caller writes entirely.
    pub fn i64s_to_overwrite(&self, n: usize) -> Vec<i64> {
        take(&self.i64s, n, None, 0)
    }

    /// Returns a tensor's buffer for reuse.
    pub fn recycle(&self, t: Tensor) {
        match t {
            Tensor::F32 { data, .. } => give(&self.f32s, data),
            Tensor::I64 { data, .. } => give(&self.i64s, data),
        }
    }
}
