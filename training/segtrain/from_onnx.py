"""Recover a trainable SegNetLite checkpoint from an exported ONNX file (warm start when no .pt was kept).

    python -m segtrain.from_onnx --onnx ../models/segnet.onnx --data DIR --out runs/segnet_init.pt [--bottleneck 3]

The export folds every BatchNorm into its convolution, so the file holds per convolution a weight W and a
bias b (in forward order: enc1, enc2, enc3.0, enc3.1, enc4, dec4, dec3.0, dec3.1, dec2, dec1, classifier). The
recovered network keeps W and re-creates each BatchNorm so that the eval-mode function is unchanged and
training-mode BatchNorm starts near it: with z = W * x and its per-channel mean mu and deviation sigma over a
calibration batch of training images, running_mean = mu, running_var = sigma^2, gamma = sqrt(sigma^2 + eps),
beta = mu + b, so BN(z) = z + b exactly in eval mode.

Bottleneck convolutions already in the file (more than SegNetLite's 11 convolutions) are recovered like the
others. ``--bottleneck N`` inserts N new 3x3 conv + BN + ReLU layers at 1/16 resolution, initialised as the identity
(centre tap 1, calibrated BN as above): their input is a ReLU output (>= 0), so the network's function is
unchanged at the start; training then uses them. The script checks that the recovered network reproduces the
ONNX file's logits (onnxruntime) before it saves.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import onnx
import onnxruntime as ort
import torch
import torch.nn as nn
from onnx import numpy_helper

from .data import load_split, normalise
from .model import SegNetLite


def folded_convs(path: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(weight, bias) of every Conv node of the ONNX graph, in graph order."""
    m = onnx.load(path)
    init = {t.name: numpy_helper.to_array(t) for t in m.graph.initializer}
    for node in m.graph.node:
        if node.op_type == "Constant":
            init[node.output[0]] = numpy_helper.to_array(node.attribute[0].t)
    out = []
    for node in m.graph.node:
        if node.op_type == "Conv":
            w = init[node.input[1]]
            b = init[node.input[2]] if len(node.input) > 2 else np.zeros(w.shape[0], np.float32)
            out.append((w, b))
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--onnx", required=True)
    ap.add_argument("--data", required=True, help="dataset directory (calibration images from its train split)")
    ap.add_argument("--out", required=True, help="the .pt state dict to write")
    ap.add_argument("--bottleneck", type=int, default=0, help="identity-initialised convolutions to add at 1/16")
    ap.add_argument("--calib", type=int, default=64, help="calibration images")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)

    folded = folded_convs(args.onnx)
    # SegNetLite has 11 convolutions outside its bottleneck; any more in the file are bottleneck layers (recovered
    # like the others), and --bottleneck adds new identity ones after them.
    existing = len(folded) - 11
    if existing < 0:
        raise ValueError(f"{args.onnx}: {len(folded)} Conv nodes, expected at least 11 (SegNetLite)")
    model = SegNetLite(bottleneck=existing + args.bottleneck)
    bott = [layer[0] for layer in model.bottleneck] if model.bottleneck is not None else []
    main_convs = [model.enc1[0], model.enc2[0], model.enc3[0][0], model.enc3[1][0], model.enc4[0]] + bott[:existing]
    main_convs += [model.dec4[0], model.dec3[0][0], model.dec3[1][0], model.dec2[0], model.dec1[0]]
    new_convs = bott[existing:]
    bns: list[tuple[nn.Conv2d, nn.BatchNorm2d, torch.Tensor]] = []

    def seq_bn(conv: nn.Conv2d) -> nn.BatchNorm2d:
        for mod in model.modules():
            if isinstance(mod, nn.Sequential) and len(mod) == 3 and mod[0] is conv:
                return mod[1]
        raise RuntimeError("conv without BatchNorm")

    with torch.no_grad():
        for conv, (w, b) in zip(main_convs, folded[:-1]):
            if tuple(conv.weight.shape) != w.shape:
                raise ValueError(f"{args.onnx}: conv weight {w.shape}, expected {tuple(conv.weight.shape)}")
            conv.weight.copy_(torch.from_numpy(w.copy()))
            bns.append((conv, seq_bn(conv), torch.from_numpy(b.copy())))
        w, b = folded[-1]
        model.classifier.weight.copy_(torch.from_numpy(w.copy()))
        model.classifier.bias.copy_(torch.from_numpy(b.copy()))
        for conv in new_convs:
            conv.weight.zero_()
            c = conv.weight.shape[0]
            conv.weight[torch.arange(c), torch.arange(c), 1, 1] = 1.0
            bns.append((conv, seq_bn(conv), torch.zeros(c)))
        # Eval-mode identity BatchNorms (beta = folded bias): the exported function.
        for _, bn, bias in bns:
            bn.weight.fill_(1.0)
            bn.bias.copy_(bias)
            bn.running_mean.zero_()
            bn.running_var.fill_(1.0 - bn.eps)

    # Calibration statistics of every pre-BN activation z = W * x.
    x_train, _ = load_split(args.data, "train")
    rng = np.random.default_rng(0)
    sel = rng.choice(len(x_train), size=min(args.calib, len(x_train)), replace=False)
    stats: dict[int, list[torch.Tensor]] = {id(c): [torch.zeros(c.out_channels, dtype=torch.float64)] * 3 for c, _, _ in bns}

    def hook(mod, _inp, out):
        s = stats[id(mod)]
        o = out.detach().double()
        stats[id(mod)] = [s[0] + o.sum((0, 2, 3)), s[1] + (o * o).sum((0, 2, 3)), s[2] + o[:, 0].numel()]

    handles = [c.register_forward_hook(hook) for c, _, _ in bns]
    model.eval()
    xs = torch.from_numpy(normalise(x_train[np.sort(sel)]))
    with torch.no_grad():
        for s in range(0, len(xs), 8):
            model(xs[s : s + 8])
    for h in handles:
        h.remove()
    with torch.no_grad():
        for conv, bn, bias in bns:
            s0, s1, n = stats[id(conv)]
            mu = s0 / n
            var = (s1 / n - mu * mu).clamp_min(1e-8)
            bn.running_mean.copy_(mu.float())
            bn.running_var.copy_(var.float())
            bn.weight.copy_(torch.sqrt(var + bn.eps).float())
            bn.bias.copy_((mu + bias.double()).float())

    # The recovered network must reproduce the file.
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    sess = ort.InferenceSession(args.onnx, so, providers=["CPUExecutionProvider"])
    x = xs[:2].numpy()
    ref = np.concatenate([sess.run(["logits"], {"image": x[i : i + 1]})[0] for i in range(len(x))])
    with torch.no_grad():
        got = model(torch.from_numpy(x)).numpy()
    report = {
        "onnx": args.onnx,
        "bottleneck_recovered": existing,
        "bottleneck_added": args.bottleneck,
        "max_abs_logit_diff": float(np.abs(ref - got).max()),
        "argmax_agree": float((ref.argmax(1) == got.argmax(1)).mean()),
    }
    print(json.dumps(report))
    if report["argmax_agree"] < 0.999:
        raise SystemExit(f"{args.onnx}: recovered network disagrees with the file ({report})")
    torch.save(model.state_dict(), args.out)


if __name__ == "__main__":
    main()
