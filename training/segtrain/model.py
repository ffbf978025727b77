"""A compact SegNet-style encoder-decoder and the Luc et al. (2016) discriminator.

SegNet (Badrinarayanan et al.): the encoder max-pools with 2x2 windows and keeps the argmax positions
("pooling indices"); the decoder puts each value back at its recorded position (max-unpooling) and densifies
the sparse map with convolutions. This keeps boundaries sharp without skip connections of full feature maps.

The unpooling is written as ``zeros.scatter(2, idx.flatten(2), y.flatten(2))``, which is exactly
``F.max_unpool2d`` (every pooling window writes its own distinct position) and exports to ONNX as
``ScatterElements``; ``torch.nn.MaxUnpool2d`` has no ONNX export at the opsets used here.
"""

from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F

# Network classes: the simulator's label ids (scenes::ObjectClass), unchanged.
CLASSES = ["background", "engine", "funnel", "oil_bottle", "cap", "robot"]


def conv_bn_relu(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


def unpool(y: torch.Tensor, idx: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    """Max-unpooling: ``y`` (N, C, h, w) written at flat positions ``idx`` of a zero map shaped ``like``."""
    n, c, hh, ww = like.shape
    out = torch.zeros((n, c, hh * ww), dtype=y.dtype, device=y.device)
    out = out.scatter(2, idx.flatten(2), y.flatten(2))
    return out.view(n, c, hh, ww)


class SegNetLite(nn.Module):
    """Four pooling stages (1/16 resolution at the bottleneck), pooling indices for every unpooling.

    Input: (N, 3, H, W) normalised RGB with H, W multiples of 16. Output: (N, C, H, W) class logits.
    """

    def __init__(
        self, num_classes: int = len(CLASSES), width: tuple[int, int, int, int] = (16, 32, 64, 64), bottleneck: int = 0
    ):
        super().__init__()
        c1, c2, c3, c4 = width
        self.enc1 = conv_bn_relu(3, c1)
        self.enc2 = conv_bn_relu(c1, c2)
        self.enc3 = nn.Sequential(conv_bn_relu(c2, c3), conv_bn_relu(c3, c3))
        self.enc4 = conv_bn_relu(c3, c4)
        self.dec4 = conv_bn_relu(c4, c3)
        self.dec3 = nn.Sequential(conv_bn_relu(c3, c3), conv_bn_relu(c3, c2))
        self.dec2 = conv_bn_relu(c2, c1)
        self.dec1 = conv_bn_relu(c1, c1)
        self.classifier = nn.Conv2d(c1, num_classes, 1)
        # Optional 3x3 convolutions at 1/16 resolution between the last pooling and the first unpooling: cheap
        # (20x15 pixels at a 320x240 input) and each widens the receptive field by 32 input pixels.
        self.bottleneck = nn.Sequential(*[conv_bn_relu(c4, c4) for _ in range(bottleneck)]) if bottleneck else None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        e1 = self.enc1(x)
        p1, i1 = F.max_pool2d(e1, 2, 2, return_indices=True)
        e2 = self.enc2(p1)
        p2, i2 = F.max_pool2d(e2, 2, 2, return_indices=True)
        e3 = self.enc3(p2)
        p3, i3 = F.max_pool2d(e3, 2, 2, return_indices=True)
        e4 = self.enc4(p3)
        p4, i4 = F.max_pool2d(e4, 2, 2, return_indices=True)
        if self.bottleneck is not None:
            p4 = self.bottleneck(p4)
        d4 = self.dec4(unpool(p4, i4, e4))
        d3 = self.dec3(unpool(d4, i3, e3))
        d2 = self.dec2(unpool(d3, i2, e2))
        d1 = self.dec1(unpool(d2, i1, e1))
        return self.classifier(d1)


def bottleneck_depth(state: dict) -> int:
    """Number of bottleneck convolutions recorded in a SegNetLite state dict (0 for the original network)."""
    return len({k.split(".")[1] for k in state if k.startswith("bottleneck.")})


def load_segnet(path: str) -> SegNetLite:
    """A SegNetLite built to the shape of the checkpoint at ``path`` and loaded from it."""
    state = torch.load(path, map_location="cpu")
    model = SegNetLite(bottleneck=bottleneck_depth(state))
    model.load_state_dict(state)
    return model


class Discriminator(nn.Module):
    """Luc et al. 2016 ("basic" input): tells (image, label map) pairs with the true labels from pairs with
    predicted class probabilities. Image and label map go through one strided conv each, then a shared
    strided stack, global average pooling and one logit (1 = "ground truth")."""

    def __init__(self, num_classes: int = len(CLASSES)):
        super().__init__()
        self.img = nn.Sequential(nn.Conv2d(3, 16, 3, 2, 1), nn.LeakyReLU(0.2, inplace=True))
        self.lab = nn.Sequential(nn.Conv2d(num_classes, 16, 3, 2, 1), nn.LeakyReLU(0.2, inplace=True))
        layers = []
        c = 32
        for cout in (32, 64, 64, 128):
            layers += [nn.Conv2d(c, cout, 3, 2, 1), nn.LeakyReLU(0.2, inplace=True)]
            c = cout
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(c, 1)

    def forward(self, image: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        h = torch.cat([self.img(image), self.lab(labels)], 1)
        h = self.body(h).mean(dim=(2, 3))
        return self.head(h).squeeze(1)


def scaled_ground_truth(onehot: torch.Tensor, probs: torch.Tensor, tau: float = 0.9) -> torch.Tensor:
    """Luc et al.'s "scaling" encoding of the true label map, so the discriminator cannot win by spotting
    exact one-hot vectors: the true class gets max(tau, p_true), the others share the rest in proportion to the
    predicted probabilities."""
    p_true = (probs * onehot).sum(1, keepdim=True)
    t = torch.clamp(p_true, min=tau)
    rest = probs * (1 - onehot)
    rest_sum = rest.sum(1, keepdim=True).clamp_min(1e-6)
    return onehot * t + rest / rest_sum * (1 - t)
