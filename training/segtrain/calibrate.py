"""Per-class logit offsets tuned on training images, folded into the classifier bias.

    python -m segtrain.calibrate --checkpoint runs/segnet/model.pt --data DIR --out runs/segnet/model_cal.pt

Cross-entropy training (class weights especially) leaves the decision boundaries where they best serve the loss,
not the IoU: the small classes can be over- or under-predicted. This adds an offset b_c to each class logit,
chosen by coordinate descent on a grid to maximise the mean IoU over all six classes on ``--images`` training
images (never the held-out split), and writes the checkpoint with b added to the 1x1 classifier's bias (the
argmax of logits + b is what the exported network then computes). Seeded image choice.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from .data import load_split, normalise
from .metrics import confusion, iou_from_confusion
from .model import CLASSES, load_segnet


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--images", type=int, default=300, help="training images used")
    ap.add_argument("--stride", type=int, default=2, help="pixel subsampling of the stored logits")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    model = load_segnet(args.checkpoint)
    model.eval()
    x, y = load_split(args.data, "train")
    rng = np.random.default_rng(args.seed)
    sel = np.sort(rng.choice(len(x), size=min(args.images, len(x)), replace=False))
    s = args.stride
    logits, truth = [], []
    with torch.no_grad():
        for k in range(0, len(sel), 8):
            idx = sel[k : k + 8]
            out = model(torch.from_numpy(normalise(x[idx]))).numpy()[:, :, ::s, ::s]
            logits.append(out.transpose(0, 2, 3, 1).reshape(-1, len(CLASSES)))
            truth.append(y[idx][:, ::s, ::s].reshape(-1))
    logits = np.concatenate(logits)
    truth = np.concatenate(truth)

    def score(b: np.ndarray) -> tuple[float, np.ndarray]:
        iou = iou_from_confusion(confusion((logits + b).argmax(1), truth, len(CLASSES)))
        return float(np.nanmean(iou)), iou

    b = np.zeros(len(CLASSES), np.float32)
    best, iou0 = score(b)
    start = best
    grid = np.linspace(-1.5, 1.5, 13, dtype=np.float32)
    for step in (1.0, 0.35, 0.12):
        for _ in range(2):
            for c in range(1, len(CLASSES)):  # background stays the reference
                for d in grid * step:
                    t = b.copy()
                    t[c] += d
                    v, _ = score(t)
                    if v > best + 1e-6:
                        best, b = v, t
    _, iou1 = score(b)
    state = model.state_dict()
    state["classifier.bias"] = state["classifier.bias"] + torch.from_numpy(b)
    torch.save(state, args.out)
    report = {
        "offsets": dict(zip(CLASSES, b.round(3).tolist())),
        "train_mean_iou_all_before": start,
        "train_mean_iou_all_after": best,
        "train_iou_before": dict(zip(CLASSES, np.round(iou0, 4).tolist())),
        "train_iou_after": dict(zip(CLASSES, np.round(iou1, 4).tolist())),
        "images": int(len(sel)),
        "stride": s,
    }
    print(json.dumps(report, indent=2))
    with open(args.out + ".json", "w") as f:
        json.dump(report, f, indent=2)


if __name__ == "__main__":
    main()
