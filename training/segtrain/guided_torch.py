"""The guided-filter refinement of ``segtrain.refine`` written in torch, differentiable, so that the network can
be trained through it (``train --refine-loss``): the loss then scores the labels the Rust segmenter outputs
rather than the raw argmax.

The same computation as the numpy reference (which is the one the Rust test compares with): fits on the
image reduced by ``s`` (``s x s`` box means) with radius ``r // s``, window means over the window clipped
at the border, a 3x3 solve per pixel, the fits' means interpolated back bilinearly (pixel centres aligned,
clamped at the border), evaluated with the full-size guide; the last class is one minus the others.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from .refine import DEFAULT_EPS, DEFAULT_RADIUS, DEFAULT_SUBSAMPLE


def _window_sums(a: torch.Tensor, r: int, dim: int) -> torch.Tensor:
    """Sums over [i - r, i + r] along ``dim`` with the outside counted as zero (= the clipped window's sum),
    from one running sum: O(1) per element whatever r is (avg_pool2d costs O(r) and dominated training)."""
    n = a.shape[dim]
    pad = [0, 0] * (a.dim() - 1 - dim % a.dim()) + [r + 1, r]
    c = F.pad(a, pad).cumsum(dim)
    return c.narrow(dim, 2 * r + 1, n) - c.narrow(dim, 0, n)


def box_mean(a: torch.Tensor, r: int) -> torch.Tensor:
    """(N, C, H, W) -> the mean over each pixel's (2r+1)^2 window clipped to the image. Separable: the
    clipped window's pixel count is the product of its row and column counts."""
    h, w = a.shape[-2:]

    def counts(n: int) -> torch.Tensor:
        i = torch.arange(n)
        return ((i + r).clamp(max=n - 1) - (i - r).clamp(min=0) + 1).to(a.dtype)

    s = _window_sums(_window_sums(a, r, -1), r, -2)
    return s / (counts(h)[:, None] * counts(w)[None, :])


def guided_filter(
    guide: torch.Tensor,
    probs: torch.Tensor,
    r: int = DEFAULT_RADIUS,
    eps: float = DEFAULT_EPS,
    s: int = DEFAULT_SUBSAMPLE,
) -> torch.Tensor:
    """guide (N, 3, H, W) colours in 0..1, probs (N, C, H, W) summing to one per pixel -> refined (N, C, H, W).
    Gradients flow to ``probs`` (and to ``guide``, which callers normally pass detached)."""
    n, _, h, w = guide.shape
    if h % s or w % s:
        s = 1
    rl = r // s
    gs = F.avg_pool2d(guide, s) if s > 1 else guide
    ps = F.avg_pool2d(probs[:, :-1], s) if s > 1 else probs[:, :-1]
    mi = box_mean(gs, rl)  # (N, 3, h, w)
    pairs = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
    prods = torch.stack([gs[:, a] * gs[:, b] for a, b in pairs], 1)
    mom = box_mean(prods, rl) - torch.stack([mi[:, a] * mi[:, b] for a, b in pairs], 1)
    cov = torch.stack(
        [
            torch.stack([mom[:, 0], mom[:, 1], mom[:, 2]], -1),
            torch.stack([mom[:, 1], mom[:, 3], mom[:, 4]], -1),
            torch.stack([mom[:, 2], mom[:, 4], mom[:, 5]], -1),
        ],
        -2,
    )  # (N, h, w, 3, 3)
    cov = cov + eps * torch.eye(3, dtype=cov.dtype, device=cov.device)
    c1 = ps.shape[1]
    mp = box_mean(ps, rl)  # (N, C-1, h, w)
    gp = (gs[:, :, None] * ps[:, None]).flatten(1, 2)  # (N, 3*(C-1), h, w)
    cip = box_mean(gp, rl).view(n, 3, c1, *ps.shape[2:]) - mi[:, :, None] * mp[:, None]  # (N, 3, C-1, h, w)
    rhs = cip.permute(0, 3, 4, 1, 2)  # (N, h, w, 3, C-1)
    a_ = torch.linalg.solve(cov, rhs)  # (N, h, w, 3, C-1)
    a_ = a_.permute(0, 3, 4, 1, 2)  # (N, 3, C-1, h, w)
    b_ = mp - (a_ * mi[:, :, None]).sum(1)  # (N, C-1, h, w)
    ma = box_mean(a_.flatten(1, 2), rl)
    mb = box_mean(b_, rl)
    if s > 1:
        ma = F.interpolate(ma, scale_factor=s, mode="bilinear", align_corners=False)
        mb = F.interpolate(mb, scale_factor=s, mode="bilinear", align_corners=False)
    ma = ma.view(n, 3, c1, h, w)
    out = (ma * guide[:, :, None]).sum(1) + mb  # (N, C-1, H, W)
    return torch.cat([out, 1.0 - out.sum(1, keepdim=True)], 1)


def main() -> None:
    """``python -m segtrain.guided_torch``: checks this against the numpy reference on a random image with
    random smooth probabilities (max abs difference and argmax agreement)."""
    import numpy as np

    from . import refine

    rng = np.random.default_rng(0)
    guide = rng.random((3, 240, 320), dtype=np.float32)
    logits = rng.normal(size=(6, 30, 40)).astype(np.float32).repeat(8, 1).repeat(8, 2) * 3
    probs = refine.softmax(logits)
    want = refine.guided_filter(guide, probs, DEFAULT_RADIUS, DEFAULT_EPS, DEFAULT_SUBSAMPLE)
    got = guided_filter(torch.from_numpy(guide)[None], torch.from_numpy(probs)[None])[0].numpy()
    diff = float(np.abs(got - want).max())
    agree = float((got.argmax(0) == want.argmax(0)).mean())
    print(f"max abs difference {diff:.2e}, argmax agreement {agree:.5f}")
    if diff > 2e-3 or agree < 0.999:
        raise SystemExit("the torch guided filter does not match segtrain.refine")


if __name__ == "__main__":
    main()
