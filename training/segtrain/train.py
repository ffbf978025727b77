"""Train SegNetLite on a `dsr dataset` directory, with or without the adversarial term of Luc et al. 2016.

    python -m segtrain.train --data DIR --out runs/segnet_a --adversarial --minutes 35

Loss of the segmentor: class-weighted cross-entropy, plus (``--adversarial``) ``lambda * BCE(D(x, softmax(s(x))), 1)``
-- the segmentor is trained to make the discriminator take its predictions for ground truth. The discriminator
is trained on (image, scaled true label map) = 1 and (image, predicted probabilities) = 0. The adversarial term
ramps up linearly after a warm-up of plain cross-entropy (``--warmup``, fraction of the budget).
``--refine-loss W`` adds W times the cross-entropy (and soft Dice) of the guided-filter *refined* probabilities
(``segtrain.guided_torch``, the labels the Rust segmenter outputs): the network is trained through its
post-processing.

Training runs for a wall-clock budget (``--minutes``), with a cosine learning-rate decay over that budget, so that
both variants get the same CPU time. Random crops (``--crop``) and horizontal flips; seeded.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from .data import MEAN, STD, load_split, normalise, summary
from .guided_torch import guided_filter
from .metrics import confusion, iou_from_confusion
from .model import CLASSES, Discriminator, SegNetLite, bottleneck_depth, scaled_ground_truth
from .refine import refined_labels_from_probs


def class_weights(fractions: list[float], power: float = 0.25) -> torch.Tensor:
    """(f_background / f_c)^power, clipped to [1, 4]: a mild boost for the small classes (power 0: uniform).
    The boost trades precision for recall: it moves the decision boundary into the background."""
    f = np.maximum(np.array(fractions, np.float64), 1e-6)
    w = np.clip((f[0] / f) ** power, 1.0, 4.0)
    return torch.tensor(w, dtype=torch.float32)


def soft_dice(probs: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """1 - soft Dice over the batch, averaged over the foreground classes (1..C-1): an overlap term that does
    not let the large background class dominate, so the small classes (funnel, bottle, cap) count as much as
    the engine. ``probs``: (N, C, H, W) class probabilities."""
    onehot = F.one_hot(target, probs.shape[1]).permute(0, 3, 1, 2).to(probs.dtype)
    inter = (probs * onehot).sum((0, 2, 3))
    denom = probs.sum((0, 2, 3)) + onehot.sum((0, 2, 3))
    dice = (2 * inter + 1.0) / (denom + 1.0)
    return (1 - dice[1:]).mean()


def colour_jitter(xb: np.ndarray, rng: np.random.Generator, amount: float) -> np.ndarray:
    """(N, H, W, 3) uint8 -> normalised float32 NCHW with a random per-image brightness, per-channel gain and
    offset: v' = clip(v/255 * g_c + o, 0, 1), g_c = b * U(1 - a/2, 1 + a/2), b ~ U(1 - a, 1 + a),
    o ~ U(-a/2, a/2). ``amount`` = 0 gives exactly ``normalise``."""
    if amount <= 0:
        return normalise(xb)
    n = len(xb)
    b = rng.uniform(1 - amount, 1 + amount, (n, 1, 1, 1))
    g = b * rng.uniform(1 - amount / 2, 1 + amount / 2, (n, 1, 1, 3))
    o = rng.uniform(-amount / 2, amount / 2, (n, 1, 1, 1))
    x = np.clip(xb.astype(np.float32) / np.float32(255.0) * g.astype(np.float32) + o.astype(np.float32), 0, 1)
    x = (x - np.array(MEAN, np.float32)) / np.array(STD, np.float32)
    return np.ascontiguousarray(x.transpose(0, 3, 1, 2).astype(np.float32))


def evaluate(
    model: torch.nn.Module, x_u8: np.ndarray, y: np.ndarray, batch: int = 8, refine: bool = False, flip: bool = False
) -> dict:
    """Per-class IoU and the confusion matrix (rows: truth, columns: prediction) over the whole split, plus the mean and σ over images of the per-image mean IoU over
    engine, funnel and oil bottle (classes present in the image's truth or prediction). ``refine``: score the
    guided-filter refined labels (``segtrain.refine``, the Rust segmenter's default) instead of the argmax.
    ``flip``: average the class probabilities with the mirrored image's (the Rust segmenter's flip averaging)."""

    model.eval()
    n_cls = len(CLASSES)
    cm = np.zeros((n_cls, n_cls), np.int64)
    per_image = []
    with torch.no_grad():
        for s in range(0, len(x_u8), batch):
            xs = x_u8[s : s + batch]
            probs = model(torch.from_numpy(normalise(xs))).softmax(1).numpy()
            if flip:
                mirrored = model(torch.from_numpy(normalise(np.ascontiguousarray(xs[:, :, ::-1])))).softmax(1).numpy()
                probs = 0.5 * (probs + mirrored[:, :, :, ::-1])
            if refine:
                pred = np.stack([refined_labels_from_probs(xs[i], p) for i, p in enumerate(probs)])
            else:
                pred = probs.argmax(1)
            for p, t in zip(pred, y[s : s + batch]):
                c = confusion(p, t, n_cls)
                cm += c
                iou = iou_from_confusion(c)[1:4]
                if np.isfinite(iou).any():
                    per_image.append(float(np.nanmean(iou)))
    iou = iou_from_confusion(cm)
    return {
        "iou": {name: (None if not np.isfinite(v) else float(v)) for name, v in zip(CLASSES, iou)},
        "mean_iou_engine_funnel_bottle": float(np.nanmean(iou[1:4])),
        "per_image_mean_iou": float(np.mean(per_image)) if per_image else None,
        "per_image_sigma_iou": float(np.std(per_image)) if per_image else None,
        "images": int(len(x_u8)),
        "refined": refine,
        "flip_averaged": flip,
        "pixel_accuracy": float(np.trace(cm) / cm.sum()),
        "confusion_truth_rows": cm.tolist(),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="dataset directory written by `dsr dataset`")
    ap.add_argument("--out", required=True, help="output directory (checkpoint, metrics, log)")
    ap.add_argument("--adversarial", action="store_true", help="add the Luc et al. adversarial term")
    ap.add_argument("--lam", type=float, default=0.1, help="weight of the adversarial term")
    ap.add_argument("--minutes", type=float, default=30.0, help="wall-clock training budget")
    ap.add_argument("--warmup", type=float, default=0.15, help="fraction of the budget before the adversarial term")
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--crop", default="160x128", help="training crop WxH (multiples of 16)")
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--init", help="start from this segmentor checkpoint (continued training)")
    ap.add_argument("--init-disc", help="start the discriminator from this checkpoint")
    ap.add_argument("--weight-power", type=float, default=0.25, help="class weights (f_bg/f_c)^p of the cross-entropy")
    ap.add_argument("--dice", type=float, default=0.0, help="weight of the soft-Dice term (foreground classes)")
    ap.add_argument(
        "--refine-loss", type=float, default=0.0, help="weight of the losses on the guided-filter refined probabilities"
    )
    ap.add_argument("--jitter", type=float, default=0.0, help="colour jitter amount (0 = none)")
    ap.add_argument("--save-every", type=float, default=10.0, help="minutes between intermediate checkpoints")
    args = ap.parse_args(argv)

    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(args.seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = open(out / "train.log", "w")

    def say(msg: str) -> None:
        print(msg, flush=True)
        log.write(msg + "\n")
        log.flush()

    meta = summary(args.data)
    x_train, y_train = load_split(args.data, "train")
    cw, ch = (int(v) for v in args.crop.split("x"))
    n, h, w = y_train.shape
    weights = class_weights(meta["train_class_fraction"], args.weight_power)
    say(f"train {n} size {w}x{h} crop {cw}x{ch} weights {weights.numpy().round(2).tolist()}")

    if args.init:
        state = torch.load(args.init, map_location="cpu")
        model = SegNetLite(bottleneck=bottleneck_depth(state))
        model.load_state_dict(state)
        say(f"segmentor initialised from {args.init}")
    else:
        model = SegNetLite()
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)
    disc = Discriminator() if args.adversarial else None
    if disc is not None and args.init_disc:
        disc.load_state_dict(torch.load(args.init_disc, map_location="cpu"))
        say(f"discriminator initialised from {args.init_disc}")
    opt_d = torch.optim.Adam(disc.parameters(), lr=2e-4, betas=(0.5, 0.999)) if disc else None
    params = sum(p.numel() for p in model.parameters())
    say(f"segmentor parameters {params}" + (f", discriminator {sum(p.numel() for p in disc.parameters())}" if disc else ""))

    budget = args.minutes * 60.0
    t0 = time.time()
    step = 0
    ema = None
    next_save = args.save_every * 60.0
    while True:
        if time.time() - t0 >= next_save:
            torch.save(model.state_dict(), out / "model.pt")
            next_save += args.save_every * 60.0
        frac = (time.time() - t0) / budget
        if frac >= 1.0:
            break
        lr = args.lr * 0.5 * (1 + math.cos(math.pi * frac))
        for g in opt.param_groups:
            g["lr"] = lr
        idx = rng.integers(0, n, args.batch)
        ox = rng.integers(0, w - cw + 1, args.batch)
        oy = rng.integers(0, h - ch + 1, args.batch)
        flip = rng.random(args.batch) < 0.5
        xb = np.stack([x_train[i, b : b + ch, a : a + cw] for i, a, b in zip(idx, ox, oy)])
        yb = np.stack([y_train[i, b : b + ch, a : a + cw] for i, a, b in zip(idx, ox, oy)])
        xb[flip] = xb[flip][:, :, ::-1]
        yb[flip] = yb[flip][:, :, ::-1]
        xt = torch.from_numpy(colour_jitter(xb, rng, args.jitter))
        yt = torch.from_numpy(yb.astype(np.int64))

        model.train()
        logits = model(xt)
        ce = F.cross_entropy(logits, yt, weight=weights)
        loss = ce
        dice = torch.zeros(())
        if args.dice > 0:
            dice = soft_dice(logits.softmax(1), yt)
            loss = loss + args.dice * dice
        ref = torch.zeros(())
        if args.refine_loss > 0:
            # The same losses on the guided-filter refined probabilities (the labels the Rust segmenter
            # outputs), guided by the image the network saw. The filter can overshoot [0, 1]: clamped, so
            # overshooting earns nothing.
            guide = (xt * torch.tensor(STD).view(1, 3, 1, 1) + torch.tensor(MEAN).view(1, 3, 1, 1)).detach()
            q = guided_filter(guide, logits.softmax(1)).clamp(1e-4, 1.0)
            ref = F.nll_loss(q.log(), yt, weight=weights)
            if args.dice > 0:
                ref = ref + args.dice * soft_dice(q, yt)
            loss = loss + args.refine_loss * ref
        adv_g = torch.zeros(())
        d_loss = torch.zeros(())
        lam = 0.0
        if disc is not None and frac > args.warmup:
            lam = args.lam * min(1.0, (frac - args.warmup) / 0.1)
            probs = logits.softmax(1)
            onehot = F.one_hot(yt, len(CLASSES)).permute(0, 3, 1, 2).float()
            real = scaled_ground_truth(onehot, probs.detach())
            # Discriminator step: true maps -> 1, predictions -> 0.
            d_real = disc(xt, real)
            d_fake = disc(xt, probs.detach())
            d_loss = F.binary_cross_entropy_with_logits(d_real, torch.ones_like(d_real)) + F.binary_cross_entropy_with_logits(
                d_fake, torch.zeros_like(d_fake)
            )
            opt_d.zero_grad()
            d_loss.backward()
            opt_d.step()
            # Segmentor: fool the discriminator.
            d_g = disc(xt, probs)
            adv_g = F.binary_cross_entropy_with_logits(d_g, torch.ones_like(d_g))
            loss = loss + lam * adv_g
        opt.zero_grad()
        loss.backward()
        opt.step()
        step += 1
        ema = ce.item() if ema is None else 0.98 * ema + 0.02 * ce.item()
        if step % 50 == 0:
            say(
                f"step {step} t {time.time() - t0:.0f}s lr {lr:.2e} ce {ema:.4f} dice {dice.item():.3f} ref {ref.item():.4f} adv {adv_g.item():.3f} d {d_loss.item():.3f} lam {lam:.3f}"
            )
    train_s = time.time() - t0
    say(f"trained {step} steps in {train_s:.0f} s")
    torch.save(model.state_dict(), out / "model.pt")
    if disc is not None:
        torch.save(disc.state_dict(), out / "disc.pt")
    x_held, y_held = load_split(args.data, "heldout")
    metrics = evaluate(model, x_held, y_held)
    metrics["refined_eval"] = evaluate(model, x_held, y_held, refine=True)
    metrics.update(
        {
            "variant": "SegNet-A (adversarial)" if args.adversarial else "SegNet (cross-entropy only)",
            "adversarial": bool(args.adversarial),
            "lambda": args.lam if args.adversarial else 0.0,
            "steps": step,
            "batch": args.batch,
            "crop": args.crop,
            "train_seconds": round(train_s, 1),
            "threads": args.threads,
            "parameters": params,
            "train_images": int(n),
            "dataset_seed": meta.get("seed"),
            "init": args.init,
            "lr": args.lr,
            "dice": args.dice,
            "weight_power": args.weight_power,
            "jitter": args.jitter,
            "refine_loss": args.refine_loss,
            "bottleneck": bottleneck_depth(model.state_dict()),
        }
    )
    with open(out / "metrics.json", "w") as f:
        json.dump(metrics, f, indent=2)
    say(json.dumps(metrics, indent=2))


if __name__ == "__main__":
    main()
