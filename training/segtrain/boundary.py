"""Where a model's held-out errors lie: in a band around the true label boundaries or inside the regions.

    python -m segtrain.boundary --onnx ../models/segnet.onnx --data DIR [--band 1 2 3] [--refine] [--out boundary.json]

A pixel is within ``b`` pixels of a boundary when some pixel of its (2b+1)x(2b+1) neighbourhood has another
true label. For each band the report gives the share of the band in all pixels, the share of the wrong
predictions that fall in it, and the mean IoU (engine, funnel, oil bottle) with the band left out -- what the
same network would score if it were exact at boundaries. A large share of errors in a 1-2 px band says the
network resolution (320x240, one network pixel = 2x2 Kinect pixels) limits the score; errors inside regions say
the network misses or invents objects.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from .data import load_split, normalise
from .evaluate import OrtModel
from .metrics import confusion, emit, iou_from_confusion
from .model import CLASSES, load_segnet
from .refine import refined_labels


def near_boundary(labels: np.ndarray, band: int) -> np.ndarray:
    """(H, W) bool: some pixel within Chebyshev distance ``band`` has another label (image edges do not count)."""
    h, w = labels.shape
    pad = np.pad(labels, band, mode="edge")
    out = np.zeros((h, w), bool)
    for dy in range(-band, band + 1):
        for dx in range(-band, band + 1):
            if dx or dy:
                out |= pad[band + dy : band + dy + h, band + dx : band + dx + w] != labels
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--onnx")
    src.add_argument("--checkpoint")
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="heldout")
    ap.add_argument("--band", type=int, nargs="+", default=[1, 2, 3], help="band half-widths in pixels")
    ap.add_argument("--limit", type=int, help="first N images only")
    ap.add_argument("--refine", action="store_true", help="score the guided-filter refined labels (the Rust default)")
    ap.add_argument("--out")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    model = OrtModel(args.onnx) if args.onnx else load_segnet(args.checkpoint)
    model.eval()
    x, y = load_split(args.data, args.split)
    if args.limit:
        x, y = x[: args.limit], y[: args.limit]
    n_cls = len(CLASSES)
    total = 0
    wrong = 0
    band_px = {b: 0 for b in args.band}
    band_wrong = {b: 0 for b in args.band}
    cm_out = {b: np.zeros((n_cls, n_cls), np.int64) for b in args.band}
    with torch.no_grad():
        for s in range(0, len(x), 8):
            logits = model(torch.from_numpy(normalise(x[s : s + 8]))).numpy()
            if args.refine:
                pred = np.stack([refined_labels(x[s + i], l) for i, l in enumerate(logits)])
            else:
                pred = logits.argmax(1)
            for p, t in zip(pred, y[s : s + 8]):
                err = p != t
                total += t.size
                wrong += int(err.sum())
                for b in args.band:
                    m = near_boundary(t, b)
                    band_px[b] += int(m.sum())
                    band_wrong[b] += int((err & m).sum())
                    cm_out[b] += confusion(p[~m], t[~m], n_cls)
    iou_out = {b: iou_from_confusion(cm_out[b]) for b in args.band}
    report = {
        "onnx": args.onnx,
        "checkpoint": args.checkpoint,
        "split": args.split,
        "refined": bool(args.refine),
        "images": int(len(x)),
        "error_rate": wrong / total,
        "bands": [
            {
                "band_px": b,
                "share_of_pixels": band_px[b] / total,
                "share_of_errors": band_wrong[b] / max(wrong, 1),
                "mean_iou_engine_funnel_bottle_outside_band": float(np.nanmean(iou_out[b][1:4])),
                "iou_outside_band": {c: (None if not np.isfinite(v) else float(v)) for c, v in zip(CLASSES, iou_out[b])},
            }
            for b in args.band
        ],
    }
    emit(report, args.out)


if __name__ == "__main__":
    main()
