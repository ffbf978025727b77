//! Each operator against a direct, obviously-correct implementation.

use std::collections::HashMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{run, NodeCtx};
use crate::segmentation::onnx::{Attribute, BufferPool, OnnxError, Tensor};

fn rand_f32(n: usize, seed: u64) -> Vec<f32> {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| r.random_range(-1.0f32..1.0)).collect()
}

fn f(shape: &[usize], data: Vec<f32>) -> Tensor {
    Tensor::F32 { shape: shape.to_vec(), data }
}

fn i(shape: &[usize], data: Vec<i64>) -> Tensor {
    Tensor::I64 { shape: shape.to_vec(), data }
}

fn ints(v: &[i64]) -> Attribute {
    Attribute::Ints(v.to_vec())
}

fn call(
    op: &str,
    attrs: &[(&str, Attribute)],
    inputs: &[Option<&Tensor>],
    n_out: usize,
) -> Result<Vec<Tensor>, OnnxError> {
    let attrs: HashMap<String, Attribute> = attrs.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
    let pool = BufferPool::default();
    run(&NodeCtx { op, name: "test", attrs: &attrs, fused_relu: false, pool: &pool }, inputs, n_out)
}

/// Direct convolution, f64 accumulation.
#[allow(clippy::too_many_arguments)]
fn naive_conv(
    x: &[f32],
    xs: [usize; 4],
    w: &[f32],
    ws: [usize; 4],
    b: &[f32],
    s: [usize; 2],
    p: [usize; 4],
    d: [usize; 2],
) -> (Vec<f32>, [usize; 4]) {
    let [n, c, h, wi] = xs;
    let [m, _, kh, kw] = ws;
    let oh = (h + p[0] + p[2] - ((kh - 1) * d[0] + 1)) / s[0] + 1;
    let ow = (wi + p[1] + p[3] - ((kw - 1) * d[1] + 1)) / s[1] + 1;
    let mut out = vec![0.0f32; n * m * oh * ow];
    for ni in 0..n {
        for mi in 0..m {
            for oy in 0..oh {
                for ox in 0..ow {
                    let mut acc = b[mi] as f64;
                    for ci in 0..c {
                        for ky in 0..kh {
                            for kx in 0..kw {
                                let iy = (oy * s[0] + ky * d[0]) as isize - p[0] as isize;
                                let ix = (ox * s[1] + kx * d[1]) as isize - p[1] as isize;
                                if iy < 0 || ix < 0 || iy >= h as isize || ix >= wi as isize {
                                    continue;
                                }
                                let xv = x[((ni * c + ci) * h + iy as usize) * wi + ix as usize] as f64;
                                acc += xv * w[((mi * c + ci) * kh + ky) * kw + kx] as f64;
                            }
                        }
                    }
                    out[((ni * m + mi) * oh + oy) * ow + ox] = acc as f32;
                }
            }
        }
    }
    (out, [n, m, oh, ow])
}

#[test]
fn conv_matches_direct_convolution() {
    /// (input, weight, strides, pads, dilations)
    type Case = ([usize; 4], [usize; 4], [usize; 2], [usize; 4], [usize; 2]);
    let cases: [Case; 9] = [
        ([1, 3, 9, 11], [4, 3, 3, 3], [1, 1], [1, 1, 1, 1], [1, 1]),
        ([2, 3, 9, 11], [5, 3, 3, 3], [2, 2], [0, 1, 1, 0], [1, 1]),
        ([1, 2, 10, 8], [3, 2, 3, 3], [1, 2], [2, 2, 2, 2], [2, 2]),
        ([1, 6, 7, 5], [4, 6, 1, 1], [1, 1], [0, 0, 0, 0], [1, 1]),
        ([1, 2, 70, 90], [3, 2, 5, 3], [1, 1], [2, 1, 2, 1], [1, 1]),
        // Winograd F(2x2, 3x3) (16+ input channels): odd output sizes, asymmetric and no padding, 2 images,
        // several bands.
        ([1, 16, 13, 17], [8, 16, 3, 3], [1, 1], [1, 1, 1, 1], [1, 1]),
        ([2, 20, 10, 9], [5, 20, 3, 3], [1, 1], [0, 2, 1, 0], [1, 1]),
        ([1, 16, 6, 7], [3, 16, 3, 3], [1, 1], [0, 0, 0, 0], [1, 1]),
        ([1, 64, 61, 83], [64, 64, 3, 3], [1, 1], [1, 1, 1, 1], [1, 1]),
    ];
    for (k, (xs, ws, s, p, d)) in cases.into_iter().enumerate() {
        let x = rand_f32(xs.iter().product(), k as u64);
        let w = rand_f32(ws.iter().product(), 100 + k as u64);
        let b = rand_f32(ws[0], 200 + k as u64);
        let (want, shape) = naive_conv(&x, xs, &w, ws, &b, s, p, d);
        let attrs = [
            ("strides", ints(&s.map(|v| v as i64))),
            ("pads", ints(&p.map(|v| v as i64))),
            ("dilations", ints(&d.map(|v| v as i64))),
            ("kernel_shape", ints(&[ws[2] as i64, ws[3] as i64])),
        ];
        let (xt, wt, bt) = (f(&xs, x), f(&ws, w), f(&[ws[0]], b));
        let got = call("Conv", &attrs, &[Some(&xt), Some(&wt), Some(&bt)], 1).unwrap().remove(0);
        let (gs, gd) = got.f32("out").unwrap();
        assert_eq!(gs, shape, "case {k}");
        let err = gd.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        // f32 sums of c*kh*kw products of values in [-1, 1] against an f64 direct sum.
        let tol = 1e-5f32.max(2e-6 * ws[1..].iter().product::<usize>() as f32);
        assert!(err < tol, "case {k}: max error {err} (tolerance {tol})");
        // The folded Relu gives max(0, conv).
        let map: HashMap<String, Attribute> = attrs.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
        let relu = run(
            &NodeCtx { op: "Conv", name: "t", attrs: &map, fused_relu: true, pool: &BufferPool::default() },
            &[Some(&xt), Some(&wt), Some(&bt)],
            1,
        )
        .unwrap()
        .remove(0);
        let (_, rd) = relu.f32("out").unwrap();
        assert!(rd.iter().zip(gd).all(|(r, g)| *r == g.max(0.0)));
    }
    let (xt, wt) = (f(&[1, 3, 4, 4], vec![0.0; 48]), f(&[2, 2, 3, 3], vec![0.0; 36]));
    assert!(call("Conv", &[], &[Some(&xt), Some(&wt)], 1).is_err(), "channel mismatch is an error");
    let g2 = [("group", Attribute::Int(2))];
    assert!(call("Conv", &g2, &[Some(&xt), Some(&f(&[2, 3, 1, 1], vec![0.0; 6]))], 1).is_err());
}

#[test]
fn max_pool_values_and_indices_follow_the_specification() {
    let (n, c, h, w) = (2, 3, 6, 8);
    let mut x = rand_f32(n * c * h * w, 7);
    x[0] = 5.0; // a tie in the first window: the first position wins
    x[1] = 5.0;
    let xt = f(&[n, c, h, w], x.clone());
    let attrs = [("kernel_shape", ints(&[2, 2])), ("strides", ints(&[2, 2]))];
    let out = call("MaxPool", &attrs, &[Some(&xt)], 2).unwrap();
    let (vs, vd) = out[0].f32("v").unwrap();
    let (_, id) = out[1].i64("i").unwrap();
    assert_eq!(vs, [n, c, h / 2, w / 2]);
    for pi in 0..n * c {
        for oy in 0..h / 2 {
            for ox in 0..w / 2 {
                let mut best = (f32::NEG_INFINITY, 0usize);
                for dy in 0..2 {
                    for dx in 0..2 {
                        let pos = (pi * h + 2 * oy + dy) * w + 2 * ox + dx;
                        if x[pos] > best.0 {
                            best = (x[pos], pos);
                        }
                    }
                }
                let o = (pi * (h / 2) + oy) * (w / 2) + ox;
                assert_eq!(vd[o], best.0);
                assert_eq!(id[o], best.1 as i64, "indices are offsets into the whole flattened input");
            }
        }
    }
    assert_eq!(id[0], 0);
    // Without the second output only values are computed.
    assert_eq!(call("MaxPool", &attrs, &[Some(&xt)], 1).unwrap().len(), 1);
    let bad = [("kernel_shape", ints(&[2, 2])), ("storage_order", Attribute::Int(1))];
    assert!(call("MaxPool", &bad, &[Some(&xt)], 2).is_err());
}

#[test]
fn scatter_elements_writes_each_update_at_its_index() {
    let data = f(&[1, 2, 6], vec![0.0; 12]);
    let idx = i(&[1, 2, 3], vec![5, 0, 2, 1, -1, 3]);
    let upd = f(&[1, 2, 3], vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    let a = [("axis", Attribute::Int(2))];
    let out = call("ScatterElements", &a, &[Some(&data), Some(&idx), Some(&upd)], 1).unwrap().remove(0);
    let (_, d) = out.f32("o").unwrap();
    assert_eq!(d, [2.0, 0.0, 3.0, 0.0, 0.0, 1.0, 0.0, 4.0, 0.0, 6.0, 0.0, 5.0]);
    let bad = i(&[1, 2, 3], vec![6, 0, 0, 0, 0, 0]);
    assert!(call("ScatterElements", &a, &[Some(&data), Some(&bad), Some(&upd)], 1).is_err());
}

#[test]
fn slice_reshape_concat_shape_and_broadcasting() {
    let x = i(&[10], (0..10).collect());
    let s = |st: i64, en: i64, step: i64| {
        let (a, b, c, d) = (i(&[1], vec![st]), i(&[1], vec![en]), i(&[1], vec![0]), i(&[1], vec![step]));
        call("Slice", &[], &[Some(&x), Some(&a), Some(&b), Some(&c), Some(&d)], 1).unwrap().remove(0)
    };
    assert_eq!(s(8, -100, -3).i64("").unwrap().1, [8, 5, 2]);
    assert_eq!(s(-3, 1000, 1).i64("").unwrap().1, [7, 8, 9]);
    assert_eq!(s(2, 7, 2).i64("").unwrap().1, [2, 4, 6]);
    assert!(s(5, 2, 1).is_empty());
    // 2-D slice of the first element of each plane, as the exported pooling-index fix does.
    let m = i(&[1, 2, 3, 4], (0..24).collect());
    let (st, en, ax) = (i(&[2], vec![0, 0]), i(&[2], vec![1, 1]), i(&[2], vec![2, 3]));
    let out = call("Slice", &[], &[Some(&m), Some(&st), Some(&en), Some(&ax)], 1).unwrap().remove(0);
    assert_eq!(out.shape(), [1, 2, 1, 1]);
    assert_eq!(out.i64("").unwrap().1, [0, 12]);
    let sub = call("Sub", &[], &[Some(&m), Some(&out)], 1).unwrap().remove(0);
    let (_, sd) = sub.i64("").unwrap();
    assert_eq!(&sd[..12], (0..12).collect::<Vec<i64>>().as_slice());
    assert_eq!(&sd[12..], (0..12).collect::<Vec<i64>>().as_slice());
    let shape = call("Shape", &[], &[Some(&m)], 1).unwrap().remove(0);
    assert_eq!(shape.i64("").unwrap().1, [1, 2, 3, 4]);
    let target = i(&[3], vec![0, -1, 4]);
    let r = call("Reshape", &[], &[Some(&m), Some(&target)], 1).unwrap().remove(0);
    assert_eq!(r.shape(), [1, 6, 4]);
    assert!(call("Reshape", &[], &[Some(&m), Some(&i(&[2], vec![5, -1]))], 1).is_err());
    let cat = call("Concat", &[("axis", Attribute::Int(-1))], &[Some(&m), Some(&m)], 1).unwrap().remove(0);
    assert_eq!(cat.shape(), [1, 2, 3, 8]);
    assert_eq!(&cat.i64("").unwrap().1[..8], [0, 1, 2, 3, 0, 1, 2, 3]);
    let zeros = call("ConstantOfShape", &[], &[Some(&i(&[2], vec![2, 3]))], 1).unwrap().remove(0);
    assert_eq!(zeros, f(&[2, 3], vec![0.0; 6]));
    let a = f(&[2, 1], vec![1.0, 2.0]);
    let b = f(&[3], vec![10.0, 20.0, 30.0]);
    let sum = call("Add", &[], &[Some(&a), Some(&b)], 1).unwrap().remove(0);
    assert_eq!(sum, f(&[2, 3], vec![11.0, 21.0, 31.0, 12.0, 22.0, 32.0]));
    assert!(call("Add", &[], &[Some(&sum), Some(&f(&[4], vec![0.0; 4]))], 1).is_err());
    assert!(matches!(call("Softmax", &[], &[Some(&a)], 1), Err(OnnxError::Unsupported(_))));
}

#[test]
fn batch_norm_and_relu() {
    let x = f(&[1, 2, 1, 2], vec![1.0, -2.0, 3.0, 4.0]);
    let (g, b, m, v) =
        (f(&[2], vec![2.0, 1.0]), f(&[2], vec![0.5, 0.0]), f(&[2], vec![1.0, 3.0]), f(&[2], vec![4.0, 1.0]));
    let eps = [("epsilon", Attribute::Float(0.0))];
    let y = call("BatchNormalization", &eps, &[Some(&x), Some(&g), Some(&b), Some(&m), Some(&v)], 1)
        .unwrap()
        .remove(0);
    assert_eq!(y, f(&[1, 2, 1, 2], vec![0.5, -2.5, 0.0, 1.0]));
    let r = call("Relu", &[], &[Some(&x)], 1).unwrap().remove(0);
    assert_eq!(r, f(&[1, 2, 1, 2], vec![1.0, 0.0, 3.0, 4.0]));
}
