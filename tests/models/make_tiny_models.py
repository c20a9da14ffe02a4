#!/usr/bin/python3
"""Generates the tiny ONNX models the unit tests load (tests/models/*.onnx).

Run with Debian's Python and python3-onnx (opset 13):
    /usr/bin/python3 tests/models/make_tiny_models.py [OUTDIR]
The outputs are committed so that the tests run where python3-onnx is absent.
Every attribute Debian's OpenCV 4.6 ONNX importer needs (Conv kernel_shape,
strides, pads, ...) is given explicitly.

Detectors (input "images" 1x3x64x64, 10 classes): the output is
W * mean_rgb(input) + b reshaped to the layout, so it encodes fixed, known
boxes (the bias) plus one "probe" box whose score is the mean input value
after scaling (0 for a black image, 1 for a white one). The boxes, in the
64x64 input frame, are listed in DETECTOR_BOXES below; tests/unit/test_models.cpp
repeats them.

SAM pair (encoder input 1x3x64x64; embedding 1x256x64x64):
- encoder: a 1x1 convolution, each embedding channel = mean of the three
  normalised input channels.
- decoder: inputs image_embeddings, point_coords [1,2,2], point_labels [1,2],
  mask_input [1,1,256,256], has_mask_input [1], orig_im_size [2]; outputs
  masks [1,1,16,16] and iou_predictions [1,1]. The mask logit of cell (i, j)
  of a 16x16 grid over the 64x64 padded encoder frame, with cell centre
  (X, Y) = ((j + 0.5) * 4, (i + 0.5) * 4), is
  min(X - x0, x1 - X, Y - y0, y1 - Y) for the box corners (x0, y0), (x1, y1)
  given in point_coords: positive exactly inside the prompt box.
  iou_predictions = 0.1 * label0 + 0.2 * label1 (0.8 for box labels 2, 3).
"""

import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OPSET = 13
INPUT = 64
CLASSES = 10

# (cx, cy, w, h, score, class_id) in the 64x64 input frame; score None = probe.
DETECTOR_BOXES = [
    (20.0, 24.0, 16.0, 24.0, 0.90, 0),  # A: person
    (21.0, 25.0, 16.0, 24.0, 0.80, 0),  # B: duplicate of A (IoU ~0.86), suppressed by NMS
    (20.0, 24.0, 16.0, 24.0, 0.70, 2),  # C: car at A's place, kept (class-wise NMS)
    (48.0, 16.0, 8.0, 8.0, 0.95, 9),    # D: traffic light, not a dynamic class
    (48.0, 48.0, 10.0, 10.0, None, 0),  # E: probe, score = mean input in [0, 1]
    (40.0, 40.0, 6.0, 6.0, 0.10, 1),    # F: bicycle below the 0.25 threshold
]
N_BOXES = 20  # rows/columns of the v8, v5 and end-to-end outputs (the rest score 0)


def model(nodes, inputs, outputs, inits, name):
    graph = helper.make_graph(nodes, name, inputs, outputs, inits)
    m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="stagvio-tiny")
    m.ir_version = 7
    onnx.checker.check_model(m)
    return m


def affine_detector(rows, out_shape, name):
    """Output = reshape(W @ mean_rgb + b). rows: list of (bias vector, probe index or None) flattened
    in output memory order; returns the model."""
    b = np.concatenate([r[0] for r in rows]).astype(np.float32)
    w = np.zeros((b.size, 3, 1, 1), np.float32)
    off = 0
    for vec, probe in rows:
        if probe is not None:
            w[off + probe, :, 0, 0] = 1.0 / 3.0
        off += vec.size
    return _affine(w, b, out_shape, name)


def _affine(w, b, out_shape, name):
    nodes = [
        helper.make_node("GlobalAveragePool", ["images"], ["pooled"]),
        helper.make_node("Conv", ["pooled", "W", "B"], ["lin"], kernel_shape=[1, 1], strides=[1, 1],
                         pads=[0, 0, 0, 0], dilations=[1, 1], group=1),
        helper.make_node("Reshape", ["lin", "shape"], ["output0"]),
    ]
    inits = [numpy_helper.from_array(w, "W"), numpy_helper.from_array(b, "B"),
             numpy_helper.from_array(np.array(out_shape, np.int64), "shape")]
    inputs = [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, INPUT, INPUT])]
    outputs = [helper.make_tensor_value_info("output0", TensorProto.FLOAT, list(out_shape))]
    return model(nodes, inputs, outputs, inits, name)


def yolov8():
    # [1, 4 + C, N]: channel-major. Build as [N, 4+C] then transpose into W/b order.
    table = np.zeros((N_BOXES, 4 + CLASSES), np.float32)
    probe = np.zeros((N_BOXES, 4 + CLASSES), bool)
    for k, (cx, cy, w, h, s, c) in enumerate(DETECTOR_BOXES):
        table[k, :4] = (cx, cy, w, h)
        if s is None:
            probe[k, 4 + c] = True
        else:
            table[k, 4 + c] = s
    bt, pt = table.T.reshape(-1), probe.T.reshape(-1)
    wt = np.zeros((bt.size, 3, 1, 1), np.float32)
    wt[pt, :, 0, 0] = 1.0 / 3.0
    return _affine(wt, bt, [1, 4 + CLASSES, N_BOXES], "tiny_yolov8")


def yolov5():
    # [1, N, 5 + C]: cx, cy, w, h, objectness, class scores; score = obj * cls. C is 0.875 * 0.8 = 0.7
    # to exercise the product, the others have objectness 1.
    rows = []
    for k in range(N_BOXES):
        v = np.zeros(5 + CLASSES, np.float32)
        probe = None
        if k < len(DETECTOR_BOXES):
            cx, cy, w, h, s, c = DETECTOR_BOXES[k]
            v[:4] = (cx, cy, w, h)
            if s is None:
                v[4] = 1.0
                probe = 5 + c
            elif k == 2:
                v[4], v[5 + c] = 0.875, 0.8
            else:
                v[4], v[5 + c] = 1.0, s
        rows.append((v, probe))
    return affine_detector(rows, [1, N_BOXES, 5 + CLASSES], "tiny_yolov5")


def end2end():
    # [1, N, 6]: x0, y0, x1, y1, score, class_id (after the model's own NMS; B is left in to show
    # that stagvio's class-wise NMS still applies).
    rows = []
    for k in range(N_BOXES):
        v = np.zeros(6, np.float32)
        probe = None
        if k < len(DETECTOR_BOXES):
            cx, cy, w, h, s, c = DETECTOR_BOXES[k]
            v[:4] = (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
            v[5] = c
            if s is None:
                probe = 4
            else:
                v[4] = s
        rows.append((v, probe))
    return affine_detector(rows, [1, N_BOXES, 6], "tiny_end2end")


def yolox():
    # [1, cells, 5 + C] raw grid output for strides 8, 16, 32 on 64x64 (64 + 16 + 4 = 84 cells):
    # cx = (p0 + gx) * s, cy = (p1 + gy) * s, w = exp(p2) * s, h = exp(p3) * s, score = obj * cls.
    # Every box goes into the stride-8 cell that holds its centre; the other cells score 0.
    cells = []
    for s in (8, 16, 32):
        for gy in range(INPUT // s):
            for gx in range(INPUT // s):
                cells.append((s, gx, gy))
    rows = [[np.zeros(5 + CLASSES, np.float32), None] for _ in cells]
    for cx, cy, w, h, sc, c in DETECTOR_BOXES:
        s = 8
        gx, gy = int(cx // s), int(cy // s)
        k = cells.index((s, gx, gy))
        # A, B and C share a centre cell; a raw grid holds one box per cell, so later ones move to the
        # next free cell of the row (the offset p0 = cx / s - gx is then negative, which decodes the same).
        while rows[k][0][4] != 0.0:
            k += 1
            gx += 1
        v = rows[k][0]
        v[:4] = (cx / s - gx, cy / s - gy, np.log(w / s), np.log(h / s))
        if sc is None:
            v[4] = 1.0
            rows[k][1] = 5 + c
        else:
            v[4], v[5 + c] = 1.0, sc
    return affine_detector([(v, p) for v, p in rows], [1, len(cells), 5 + CLASSES], "tiny_yolox")


def sam_encoder():
    # Embedding channel k = mean of the normalised RGB channels (all 256 the same).
    w = np.full((256, 3, 1, 1), 1.0 / 3.0, np.float32)
    b = np.zeros(256, np.float32)
    nodes = [helper.make_node("Conv", ["image", "W", "B"], ["image_embeddings"], kernel_shape=[1, 1],
                              strides=[1, 1], pads=[0, 0, 0, 0], dilations=[1, 1], group=1)]
    inits = [numpy_helper.from_array(w, "W"), numpy_helper.from_array(b, "B")]
    inputs = [helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, INPUT, INPUT])]
    outputs = [helper.make_tensor_value_info("image_embeddings", TensorProto.FLOAT, [1, 256, INPUT, INPUT])]
    return model(nodes, inputs, outputs, inits, "tiny_sam_encoder")


GRID = 16


def sam_decoder():
    cell = INPUT / GRID
    centres = (np.arange(GRID, dtype=np.float32) + 0.5) * cell
    X = np.tile(centres[None, :], (GRID, 1))
    Y = np.tile(centres[:, None], (1, GRID))
    G = np.stack([X, -X, Y, -Y])[None].astype(np.float32)  # [1, 4, R, R]
    # point_coords [1, 2, 2] -> [1, 4] = (x0, y0, x1, y1) -> (-x0, x1, -y0, y1) -> [1, 4, R, R] (nearest Resize).
    sel = np.zeros((4, 4), np.float32)  # corners [1, 4] @ sel = offsets [1, 4]
    sel[0, 0], sel[2, 1], sel[1, 2], sel[3, 3] = -1.0, 1.0, -1.0, 1.0
    nodes = [
        helper.make_node("Reshape", ["point_coords", "shape14"], ["corners"]),
        helper.make_node("MatMul", ["corners", "SEL"], ["offsets14"]),
        helper.make_node("Reshape", ["offsets14", "shape4"], ["offsets"]),
        helper.make_node("Resize", ["offsets", "", "scales"], ["offsets_grid"], mode="nearest",
                         coordinate_transformation_mode="asymmetric", nearest_mode="floor"),
        helper.make_node("Add", ["offsets_grid", "G"], ["terms"]),
        helper.make_node("ReduceMin", ["terms"], ["masks"], axes=[1], keepdims=1),
        helper.make_node("MatMul", ["point_labels", "LW"], ["iou_labels"]),
    ]
    # OpenCV needs every graph input consumed: the remaining inputs enter iou_predictions with weight 0.
    acc = "iou_labels"
    for i, name in enumerate(["image_embeddings", "mask_input", "has_mask_input", "orig_im_size"]):
        nodes += [
            helper.make_node("ReduceMean", [name], [f"{name}_mean"], keepdims=1),
            helper.make_node("Reshape", [f"{name}_mean", "shape11"], [f"{name}_11"]),
            helper.make_node("MatMul", [f"{name}_11", "ZERO"], [f"{name}_0"]),
            helper.make_node("Add", [acc, f"{name}_0"], ["iou_predictions" if i == 3 else f"acc{i}"]),
        ]
        acc = f"acc{i}"
    inits = [numpy_helper.from_array(np.array([1, 4, 1, 1], np.int64), "shape4"),
             numpy_helper.from_array(np.array([1, 4], np.int64), "shape14"),
             numpy_helper.from_array(np.array([1, 1, GRID, GRID], np.float32), "scales"),
             numpy_helper.from_array(sel, "SEL"), numpy_helper.from_array(G, "G"),
             numpy_helper.from_array(np.array([[0.1], [0.2]], np.float32), "LW"),
             numpy_helper.from_array(np.array([1, 1], np.int64), "shape11"),
             numpy_helper.from_array(np.zeros((1, 1), np.float32), "ZERO")]
    inputs = [
        helper.make_tensor_value_info("image_embeddings", TensorProto.FLOAT, [1, 256, INPUT, INPUT]),
        helper.make_tensor_value_info("point_coords", TensorProto.FLOAT, [1, 2, 2]),
        helper.make_tensor_value_info("point_labels", TensorProto.FLOAT, [1, 2]),
        helper.make_tensor_value_info("mask_input", TensorProto.FLOAT, [1, 1, 256, 256]),
        helper.make_tensor_value_info("has_mask_input", TensorProto.FLOAT, [1]),
        helper.make_tensor_value_info("orig_im_size", TensorProto.FLOAT, [2]),
    ]
    outputs = [helper.make_tensor_value_info("masks", TensorProto.FLOAT, [1, 1, GRID, GRID]),
               helper.make_tensor_value_info("iou_predictions", TensorProto.FLOAT, [1, 1])]
    return model(nodes, inputs, outputs, inits, "tiny_sam_decoder")


DARKNET_CLASSES = 3


def tiny_darknet(out):
    """Darknet cfg + weights: 32x32 input, 8x8 max-pool to a 4x4 grid, a 1x1 convolution with zero
    weights (the output is its bias) and a [yolo] layer with three 8x8-px anchors. Only anchor 0 and
    class 0 are switched on (logit 4), so every cell yields one box of 8x8 px at the cell centre,
    score sigmoid(4)^2 = 0.9640; the 16 boxes touch but do not overlap."""
    filters = 3 * (5 + DARKNET_CLASSES)
    cfg = f"""[net]
batch=1
subdivisions=1
width=32
height=32
channels=3

[maxpool]
size=8
stride=8

[convolutional]
batch_normalize=0
filters={filters}
size=1
stride=1
pad=0
activation=linear

[yolo]
mask=0,1,2
anchors=8,8, 8,8, 8,8
classes={DARKNET_CLASSES}
num=3
"""
    with open(os.path.join(out, "tiny_darknet.cfg"), "w") as f:
        f.write(cfg)
    bias = np.full(filters, -10.0, np.float32)
    bias[0:4] = 0.0             # anchor 0: tx, ty, tw, th
    bias[4] = 4.0               # anchor 0 objectness
    bias[5] = 4.0               # anchor 0 class 0
    weights = np.zeros(filters * 3, np.float32)
    with open(os.path.join(out, "tiny_darknet.weights"), "wb") as f:
        np.array([0, 2, 0], np.int32).tofile(f)   # major, minor, revision
        np.array([0], np.uint64).tofile(f)         # images seen
        bias.tofile(f)
        weights.tofile(f)
    for n in ("tiny_darknet.cfg", "tiny_darknet.weights"):
        path = os.path.join(out, n)
        print(f"{path}: {os.path.getsize(path)} bytes")


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    os.makedirs(out, exist_ok=True)
    for name, fn in [("tiny_yolov8.onnx", yolov8), ("tiny_yolov5.onnx", yolov5), ("tiny_end2end.onnx", end2end),
                     ("tiny_yolox.onnx", yolox), ("tiny_sam_encoder.onnx", sam_encoder),
                     ("tiny_sam_decoder.onnx", sam_decoder)]:
        path = os.path.join(out, name)
        onnx.save(fn(), path)
        print(f"{path}: {os.path.getsize(path)} bytes")
    tiny_darknet(out)


if __name__ == "__main__":
    main()
