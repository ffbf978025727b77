"""The dataset written by `dsr dataset`: DIR/{train,heldout}/{rgb,labels}/NNNNNN.png and DIR/dataset.json.

Pre-processing (the Rust segmenter does exactly the same; see models/MODEL_CARD.md):
- RGB order, 8-bit sRGB as stored in the PNG, shape (H, W, 3) -> float32 NCHW;
- x = (v / 255 - MEAN[c]) / STD[c] per channel.
Images are already at the network size (320x240); a 640x480 frame is first reduced by a 2x2 box mean with
integer rounding, as `dsr dataset` did.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
from PIL import Image

MEAN = (0.5, 0.5, 0.5)
STD = (0.25, 0.25, 0.25)


def load_split(root: str | os.PathLike, split: str) -> tuple[np.ndarray, np.ndarray]:
    """All images and labels of a split as uint8 arrays (N, H, W, 3) and (N, H, W), cached as .npy beside the
    PNGs (the cache is rebuilt when the number of images changes)."""
    root = Path(root)
    rgb_dir, lab_dir = root / split / "rgb", root / split / "labels"
    names = sorted(p.name for p in rgb_dir.glob("*.png"))
    if not names:
        raise FileNotFoundError(f"{rgb_dir}: no PNG images (is this a `dsr dataset` directory?)")
    cache_x, cache_y = root / f"{split}_rgb.npy", root / f"{split}_labels.npy"
    if cache_x.exists() and cache_y.exists():
        x = np.load(cache_x, mmap_mode="r")
        y = np.load(cache_y, mmap_mode="r")
        if len(x) == len(names):
            return np.asarray(x), np.asarray(y)
    x = np.stack([np.asarray(Image.open(rgb_dir / n).convert("RGB")) for n in names])
    y = np.stack([np.asarray(Image.open(lab_dir / n)) for n in names])
    if y.ndim != 3 or y.shape[:3] != x.shape[:3]:
        raise ValueError(f"{lab_dir}: label images must be 8-bit single-channel and match the RGB sizes")
    np.save(cache_x, x)
    np.save(cache_y, y)
    return x, y


def summary(root: str | os.PathLike) -> dict:
    """dataset.json."""
    with open(Path(root) / "dataset.json") as f:
        return json.load(f)


def normalise(rgb_u8: np.ndarray) -> np.ndarray:
    """(N, H, W, 3) uint8 -> (N, 3, H, W) float32, the network input."""
    x = rgb_u8.astype(np.float32) / np.float32(255.0)
    x = (x - np.array(MEAN, np.float32)) / np.array(STD, np.float32)
    return np.ascontiguousarray(x.transpose(0, 3, 1, 2))


def box_reduce(rgb_u8: np.ndarray, factor: int) -> np.ndarray:
    """Box mean over factor x factor blocks with rounding half up, as `sim::dataset::box_mean_rgb`."""
    if factor == 1:
        return rgb_u8
    h, w = rgb_u8.shape[0] // factor, rgb_u8.shape[1] // factor
    s = rgb_u8[: h * factor, : w * factor].astype(np.uint32).reshape(h, factor, w, factor, 3).sum((1, 3))
    n = factor * factor
    return ((s + n // 2) // n).astype(np.uint8)
