"""Export a trained SegNetLite to ONNX, check it with onnxruntime, and write the Rust equality fixtures.

    python -m segtrain.export --checkpoint runs/segnet_a/model.pt --out ../models/segnet_a.onnx \
        --metrics runs/segnet_a/metrics.json --fixtures ../models/fixtures --data DIR

The graph: input ``image`` float32 [1, 3, 240, 320] (normalised RGB, see segtrain.data), output ``logits``
float32 [1, 6, 240, 320]; opset 17, TorchScript exporter (BatchNorm folded into the convolutions). Unpooling is
exported as ScatterElements; the all-zero scatter targets are rewritten from stored constants into
ConstantOfShape so the file holds weights only. Pre-processing facts go into the model's metadata_props, which
the Rust segmenter reads.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import torch
from onnx import helper, numpy_helper
from PIL import Image

from .data import MEAN, STD, box_reduce, load_split, normalise
from .model import CLASSES, load_segnet

OPSET = 17
INPUT_W, INPUT_H = 320, 240


def zeros_to_constant_of_shape(model: onnx.ModelProto) -> int:
    """Replaces every float Constant whose value is all zeros and larger than 1024 elements by
    ConstantOfShape(shape) with value 0. Returns how many were replaced."""
    g = model.graph
    new_nodes = []
    n = 0
    for node in g.node:
        if node.op_type == "Constant" and len(node.attribute) == 1 and node.attribute[0].name == "value":
            arr = numpy_helper.to_array(node.attribute[0].t)
            if arr.dtype == np.float32 and arr.size > 1024 and not arr.any():
                shape_name = node.output[0] + "_shape"
                new_nodes.append(
                    helper.make_node("Constant", [], [shape_name], value=numpy_helper.from_array(np.array(arr.shape, np.int64)))
                )
                new_nodes.append(
                    helper.make_node(
                        "ConstantOfShape", [shape_name], [node.output[0]], value=numpy_helper.from_array(np.zeros(1, np.float32))
                    )
                )
                n += 1
                continue
        new_nodes.append(node)
    del g.node[:]
    g.node.extend(new_nodes)
    return n


def export(checkpoint: str, out: str, metrics: dict | None) -> onnx.ModelProto:
    model = load_segnet(checkpoint)
    model.eval()
    x = torch.zeros(1, 3, INPUT_H, INPUT_W)
    torch.onnx.export(
        model,
        (x,),
        out,
        opset_version=OPSET,
        dynamo=False,
        input_names=["image"],
        output_names=["logits"],
        do_constant_folding=True,
    )
    m = onnx.load(out)
    zeros_to_constant_of_shape(m)
    meta = {
        "segicp.task": "semantic segmentation",
        "segicp.input_width": str(INPUT_W),
        "segicp.input_height": str(INPUT_H),
        "segicp.color_order": "RGB",
        "segicp.layout": "NCHW",
        "segicp.mean": ",".join(str(v) for v in MEAN),
        "segicp.std": ",".join(str(v) for v in STD),
        "segicp.scale": "1/255",
        "segicp.classes": ",".join(CLASSES),
        "segicp.resize": "integer box mean (round half up) from the frame size to the input size",
    }
    if metrics:
        meta["segicp.variant"] = metrics.get("variant", "")
        meta["segicp.heldout_mean_iou_engine_funnel_bottle"] = f"{metrics['mean_iou_engine_funnel_bottle']:.4f}"
        if "refined_eval" in metrics:  # train.py scores the guided-filter refined labels too
            refined = metrics["refined_eval"]["mean_iou_engine_funnel_bottle"]
            meta["segicp.heldout_mean_iou_engine_funnel_bottle_refined"] = f"{refined:.4f}"
    for k, v in meta.items():
        e = m.metadata_props.add()
        e.key, e.value = k, v
    m.producer_name = "segicp-dsr training/segtrain"
    m.doc_string = "SegNet-style encoder-decoder (pooling indices) for the oil-change scene; see models/MODEL_CARD.md"
    onnx.checker.check_model(m)
    onnx.save(m, out)
    return model


def run_ort(path: str, x: np.ndarray) -> np.ndarray:
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    s = ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])
    return s.run(["logits"], {"image": x})[0]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--out", required=True, help="the .onnx file to write")
    ap.add_argument("--metrics", help="metrics.json of the run (recorded in the model metadata)")
    ap.add_argument("--fixtures", help="folder for the Rust equality fixtures")
    ap.add_argument("--data", help="dataset directory (fixture images come from its held-out split)")
    ap.add_argument("--fixture-count", type=int, default=3)
    args = ap.parse_args(argv)
    metrics = json.load(open(args.metrics)) if args.metrics else None
    model = export(args.checkpoint, args.out, metrics)
    report = {"model": Path(args.out).name}
    rng = np.random.default_rng(0)
    x = rng.normal(size=(1, 3, INPUT_H, INPUT_W)).astype(np.float32)
    with torch.no_grad():
        t = model(torch.from_numpy(x)).numpy()
    o = run_ort(args.out, x)
    report["ort_vs_torch_random_max_abs"] = float(np.abs(o - t).max())
    report["ort_vs_torch_random_argmax_agree"] = float((o.argmax(1) == t.argmax(1)).mean())
    if args.fixtures and args.data:
        fx = Path(args.fixtures)
        fx.mkdir(parents=True, exist_ok=True)
        xs, _ = load_split(args.data, "heldout")
        entries = []
        images = [(f"heldout_{i:03d}", xs[i]) for i in range(args.fixture_count)]
        full = Path(args.data) / "heldout_frames"
        full_png = sorted(full.glob("**/*rgb*.png"))
        for p in full_png[:1]:
            images.append(("frame_640x480", np.asarray(Image.open(p).convert("RGB"))))
        for name, rgb in images:
            factor = rgb.shape[1] // INPUT_W
            small = box_reduce(rgb, factor)
            inp = normalise(small[None])
            with torch.no_grad():
                logits = model(torch.from_numpy(inp)).numpy()[0]
            o = run_ort(args.out, inp)[0]
            Image.fromarray(rgb).save(fx / f"{name}.rgb.png")
            Image.fromarray(logits.argmax(0).astype(np.uint8)).save(fx / f"{name}.torch_labels.png")
            # Logits at every 8th pixel of the network output, (C, H/8, W/8) float32 little-endian.
            sub = np.ascontiguousarray(logits[:, ::8, ::8]).astype("<f4")
            sub.tofile(fx / f"{name}.torch_logits_sub8.f32")
            entries.append(
                {
                    "name": name,
                    "frame_size": [int(rgb.shape[1]), int(rgb.shape[0])],
                    "sub_shape": list(sub.shape),
                    "ort_vs_torch_max_abs": float(np.abs(o - logits).max()),
                    "ort_vs_torch_argmax_agree": float((o.argmax(0) == logits.argmax(0)).mean()),
                }
            )
        report["fixtures"] = entries
        with open(fx / "fixtures.json", "w") as f:
            json.dump({"model": Path(args.out).name, "images": entries}, f, indent=2)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
