"""Edge-aware refinement of class probabilities with the colour guided filter (He, Sun and Tang 2010) in its
fast form (He and Sun 2015: the fits on the image reduced by s, their means interpolated back), the same
computation as the Rust segmenter's `perception::segmentation::refine` (window means over the (2r+1)^2
window clipped at the image border, s x s box reduction, bilinear interpolation with pixel centres aligned,
guide = the network input's colours in 0..1).

    python -m segtrain.refine --onnx ../models/segnet.onnx --data DIR [--split train] [--images 450] \
        --radius 7,11,15 --eps 1e-5,3e-5,1e-4 [--subsample 2]
    python -m segtrain.refine --onnx ../models/segnet.onnx --fixtures ../models/fixtures

The first prints the mean IoU (engine, funnel, oil bottle) of the plain argmax and of each (radius, eps); the
shipped parameters were chosen this way on the training split, and the held-out split reports them. The
second writes, for every fixture image of fixtures.json, the refined network-size labels the Rust test
compares with (`NAME.refined_labels.png`, and with flip averaging `NAME.flip_refined_labels.png`).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

DEFAULT_RADIUS = 11
DEFAULT_EPS = 1e-5
DEFAULT_SUBSAMPLE = 2


def box_mean(a: np.ndarray, r: int) -> np.ndarray:
    """Mean over each pixel's (2r+1)^2 window clipped to the image, over the last two axes (float64 sums)."""
    h, w = a.shape[-2:]

    def along(x: np.ndarray, axis: int, n: int) -> np.ndarray:
        c = np.cumsum(x, axis=axis, dtype=np.float64)
        pad = [(0, 0)] * x.ndim
        pad[axis] = (1, 0)
        c = np.pad(c, pad)
        idx = np.arange(n)
        hi = np.minimum(idx + r, n - 1) + 1
        lo = np.maximum(idx - r, 0)
        return np.take(c, hi, axis=axis) - np.take(c, lo, axis=axis)

    s = along(along(a, a.ndim - 1, w), a.ndim - 2, h)
    ny = (np.minimum(np.arange(h) + r, h - 1) - np.maximum(np.arange(h) - r, 0) + 1).astype(np.float64)
    nx = (np.minimum(np.arange(w) + r, w - 1) - np.maximum(np.arange(w) - r, 0) + 1).astype(np.float64)
    return (s / (ny[:, None] * nx[None, :])).astype(np.float32)


def reduce(a: np.ndarray, s: int) -> np.ndarray:
    """s x s box mean over the last two axes (sizes multiples of s)."""
    if s == 1:
        return a
    h, w = a.shape[-2:]
    return a.reshape(a.shape[:-2] + (h // s, s, w // s, s)).mean((-3, -1), dtype=np.float32)


def upsample(a: np.ndarray, s: int) -> np.ndarray:
    """Bilinear by s over the last two axes, pixel centres aligned, clamped at the border."""
    if s == 1:
        return a
    h, w = a.shape[-2:]

    def taps(n_out: int, n_in: int):
        u = np.clip((np.arange(n_out, dtype=np.float32) + 0.5) / s - 0.5, 0, n_in - 1)
        i0 = u.astype(int)
        return i0, np.minimum(i0 + 1, n_in - 1), (u - i0).astype(np.float32)

    y0, y1, fy = taps(h * s, h)
    x0, x1, fx = taps(w * s, w)
    rows = a[..., y0, :] + fy[:, None] * (a[..., y1, :] - a[..., y0, :])
    return rows[..., x0] + fx * (rows[..., x1] - rows[..., x0])


def guided_filter(guide: np.ndarray, probs: np.ndarray, r: int, eps: float, s: int = DEFAULT_SUBSAMPLE) -> np.ndarray:
    """guide (3, H, W) colours in 0..1, probs (C, H, W) summing to one per pixel -> refined (C, H, W): the fits on
    the image reduced by s with radius r // s (s falls back to 1 where it does not divide H and W)."""
    if guide.shape[1] % s or guide.shape[2] % s:
        s = 1
    rl = r // s
    gs, ps = reduce(guide, s), reduce(probs, s)
    mi = box_mean(gs, rl)
    cov = np.empty((3, 3) + gs.shape[1:], np.float32)
    for a in range(3):
        for b in range(a, 3):
            v = box_mean(gs[a] * gs[b], rl) - mi[a] * mi[b]
            cov[a, b] = v
            cov[b, a] = v
    inv = np.linalg.inv(cov.transpose(2, 3, 0, 1) + np.float32(eps) * np.eye(3, dtype=np.float32))  # (h, w, 3, 3)
    out = np.empty_like(probs)
    for c in range(probs.shape[0] - 1):
        p = ps[c]
        mp = box_mean(p, rl)
        cip = np.stack([box_mean(gs[a] * p, rl) - mi[a] * mp for a in range(3)], -1)
        a_ = np.einsum("hwij,hwj->hwi", inv, cip)
        b_ = mp - np.einsum("hwi,ihw->hw", a_, mi)
        ma = upsample(box_mean(np.ascontiguousarray(a_.transpose(2, 0, 1)), rl), s)
        out[c] = np.einsum("ihw,ihw->hw", ma, guide) + upsample(box_mean(b_, rl), s)
    out[-1] = 1.0 - out[:-1].sum(0)
    return out


def softmax(logits: np.ndarray) -> np.ndarray:
    e = np.exp(logits - logits.max(0, keepdims=True))
    return e / e.sum(0, keepdims=True)


def refined_labels(
    rgb_u8: np.ndarray, logits: np.ndarray, r: int = DEFAULT_RADIUS, eps: float = DEFAULT_EPS, s: int = DEFAULT_SUBSAMPLE
) -> np.ndarray:
    """Network-size RGB (H, W, 3) uint8 and its logits (C, H, W) -> refined argmax labels (H, W)."""
    return refined_labels_from_probs(rgb_u8, softmax(logits.astype(np.float32)), r, eps, s)


def refined_labels_from_probs(
    rgb_u8: np.ndarray, probs: np.ndarray, r: int = DEFAULT_RADIUS, eps: float = DEFAULT_EPS, s: int = DEFAULT_SUBSAMPLE
) -> np.ndarray:
    """As ``refined_labels`` from class probabilities (C, H, W) summing to one per pixel."""
    guide = np.ascontiguousarray(rgb_u8.astype(np.float32).transpose(2, 0, 1) / np.float32(255.0))
    return guided_filter(guide, probs.astype(np.float32), r, eps, s).argmax(0).astype(np.uint8)


def flip_averaged_probs(run, small_u8: np.ndarray) -> np.ndarray:
    """Mean class probabilities of the network on the image and on its left-right mirror (mirrored back):
    the Rust segmenter's flip averaging. ``run`` maps a network-size uint8 image to its logits (C, H, W)."""
    a = softmax(run(small_u8).astype(np.float32))
    b = softmax(run(np.ascontiguousarray(small_u8[:, ::-1])).astype(np.float32))[:, :, ::-1]
    return (0.5 * (a + b)).astype(np.float32)


def mean_iou(pred: np.ndarray, truth: np.ndarray) -> tuple[float, list[float]]:
    ious = []
    for c in (1, 2, 3):
        inter = np.logical_and(pred == c, truth == c).sum()
        union = np.logical_or(pred == c, truth == c).sum()
        ious.append(float(inter / union) if union else float("nan"))
    return float(np.mean(ious)), ious


def main(argv: list[str] | None = None) -> None:
    import onnxruntime as ort
    from PIL import Image

    from .data import box_reduce, load_split, normalise

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--onnx", required=True)
    ap.add_argument("--data", help="dataset directory (the IoU sweep)")
    ap.add_argument("--fixtures", help="write NAME.refined_labels.png for the fixture images here")
    ap.add_argument("--split", default="train")
    ap.add_argument("--images", type=int, default=450, help="the first N images of the split")
    ap.add_argument("--radius", default=str(DEFAULT_RADIUS))
    ap.add_argument("--eps", default=str(DEFAULT_EPS))
    ap.add_argument("--subsample", type=int, default=DEFAULT_SUBSAMPLE)
    ap.add_argument("--out", help="write the results as JSON here")
    args = ap.parse_args(argv)
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    sess = ort.InferenceSession(args.onnx, so, providers=["CPUExecutionProvider"])
    run = lambda small: sess.run(["logits"], {"image": normalise(small[None])})[0][0]  # noqa: E731
    if args.fixtures:
        from pathlib import Path

        fx = Path(args.fixtures)
        with open(fx / "fixtures.json") as f:
            entries = json.load(f)["images"]
        for e in entries:
            rgb = np.asarray(Image.open(fx / f"{e['name']}.rgb.png").convert("RGB"))
            small = box_reduce(rgb, rgb.shape[1] // 320)
            lab = refined_labels(small, run(small), DEFAULT_RADIUS, DEFAULT_EPS, DEFAULT_SUBSAMPLE)
            Image.fromarray(lab).save(fx / f"{e['name']}.refined_labels.png")
            flip = refined_labels_from_probs(small, flip_averaged_probs(run, small))
            Image.fromarray(flip).save(fx / f"{e['name']}.flip_refined_labels.png")
            print("wrote", fx / f"{e['name']}.refined_labels.png", "and .flip_refined_labels.png")
        return
    if not args.data:
        ap.error("--data or --fixtures")
    x, y = load_split(args.data, args.split)
    x, y = x[: args.images], y[: args.images]
    logits = [run(x[i]) for i in range(len(x))]
    base = np.stack([l.argmax(0) for l in logits])
    res = {"onnx": args.onnx, "split": args.split, "images": len(x), "argmax": mean_iou(base, y), "refined": []}
    print("argmax", res["argmax"], flush=True)
    for r in map(int, args.radius.split(",")):
        for eps in map(float, args.eps.split(",")):
            pred = np.stack([refined_labels(x[i], logits[i], r, eps, args.subsample) for i in range(len(x))])
            m = mean_iou(pred, y)
            res["refined"].append(
                {"radius": r, "eps": eps, "subsample": args.subsample, "mean_iou": m[0], "iou_engine_funnel_bottle": m[1]}
            )
            print("radius", r, "eps", eps, "subsample", args.subsample, m, flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(res, f, indent=2)


if __name__ == "__main__":
    main()
