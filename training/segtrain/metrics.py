"""Intersection over union."""

from __future__ import annotations

import json

import numpy as np


def confusion(pred: np.ndarray, truth: np.ndarray, num_classes: int) -> np.ndarray:
    """Confusion counts [truth, pred] over all pixels."""
    k = truth.astype(np.int64) * num_classes + pred.astype(np.int64)
    return np.bincount(k.ravel(), minlength=num_classes * num_classes).reshape(num_classes, num_classes)


def iou_from_confusion(cm: np.ndarray) -> np.ndarray:
    """Per-class IoU = TP / (TP + FP + FN); NaN for a class absent from both."""
    tp = np.diag(cm).astype(np.float64)
    denom = cm.sum(0) + cm.sum(1) - tp
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(denom > 0, tp / denom, np.nan)


def emit(report: dict, out: str | None) -> None:
    """Prints a metrics report as JSON and, when ``out`` is given, writes it there too."""
    print(json.dumps(report, indent=2))
    if out:
        with open(out, "w") as f:
            json.dump(report, f, indent=2)
