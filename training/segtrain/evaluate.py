"""Held-out metrics of an exported ONNX file (onnxruntime, one thread) or of a checkpoint (PyTorch), the same
numbers as at the end of training (``segtrain.train.evaluate``), plus the confusion matrix.

    python -m segtrain.evaluate --onnx ../models/segnet.onnx --data DIR [--refine] [--flip] [--out metrics.json]
    python -m segtrain.evaluate --checkpoint runs/segnet2/model_cal.pt --variant "SegNet" --data DIR --out m.json
"""

from __future__ import annotations

import argparse

import numpy as np
import onnxruntime as ort
import torch

from .data import load_split
from .metrics import emit
from .model import load_segnet
from .train import evaluate


class OrtModel:
    """Enough of an nn.Module for ``evaluate``: eval() and a call on an (N, 3, H, W) tensor."""

    def __init__(self, path: str):
        so = ort.SessionOptions()
        so.intra_op_num_threads = 1
        self.sess = ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])

    def eval(self) -> "OrtModel":
        return self

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        a = x.numpy()
        return torch.from_numpy(np.concatenate([self.sess.run(["logits"], {"image": a[i : i + 1]})[0] for i in range(len(a))]))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--onnx")
    src.add_argument("--checkpoint")
    ap.add_argument("--variant", help="recorded as the metrics' variant (export.py puts it in the model metadata)")
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="heldout")
    ap.add_argument("--refine", action="store_true", help="score the guided-filter refined labels (the Rust default)")
    ap.add_argument("--flip", action="store_true", help="average with the mirrored image's probabilities (Rust: flip averaging)")
    ap.add_argument("--out", help="write the metrics JSON here")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    model = OrtModel(args.onnx) if args.onnx else load_segnet(args.checkpoint)
    x, y = load_split(args.data, args.split)
    metrics = evaluate(model, x, y, refine=args.refine, flip=args.flip)
    metrics["onnx"] = args.onnx
    metrics["checkpoint"] = args.checkpoint
    if args.variant:
        metrics["variant"] = args.variant
    metrics["split"] = args.split
    emit(metrics, args.out)


if __name__ == "__main__":
    main()
