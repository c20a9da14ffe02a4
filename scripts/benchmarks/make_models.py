#!/usr/bin/python3
"""Generates the timing-only SAM encoder of the benchmark's Table 4 (OUT/models/).

    /usr/bin/python3 scripts/benchmarks/make_models.py OUTDIR

mobilesam_size_encoder.onnx: a SAM-family image encoder of MobileSAM's size
with RANDOM weights — its masks are meaningless; it exists so that the
encoder interval K can be timed with an encoder that costs what MobileSAM's
costs, on machines no SAM weights can reach. Input "image" 1x3x1024x1024
(SAM's S = 1024), output "image_embeddings" 1x256x64x64 (SAM's embedding),
so it pairs with tests/models/tiny_sam_decoder.onnx. A plain convolution
stack (OpenCV 4.6's ONNX importer runs it; no attention): a patch stem to
256x256, two stride-2 stages to 64x64, five 3x3 convolutions of 320 channels
there and SAM's neck (1x1 to 256 channels, then 3x3). About 5.9 M parameters
— the MobileSAM paper's TinyViT encoder has 5.78 M — and 29 G multiply-adds
per image (printed below; the TinyViT encoder's count is of this order, not
verified offline). The weights are He-scaled so that the activations stay
O(1) (no overflow or denormals to distort the timing). Deterministic (seed 0).

Needs Debian's python3-onnx and python3-numpy (opset 13); every attribute
OpenCV 4.6's importer needs (Conv kernel_shape, strides, pads) is explicit.
"""

import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OPSET = 13
S = 1024
# (out channels, kernel, stride) in order; ReLU after every layer but the last.
LAYERS = [(48, 4, 4), (64, 3, 1), (128, 3, 2), (128, 3, 1), (320, 3, 2)] + [(320, 3, 1)] * 5 + [(256, 1, 1),
                                                                                              (256, 3, 1)]


def mobilesam_size_encoder():
    rng = np.random.default_rng(0)
    nodes, inits = [], []
    cin, side, x = 3, S, "image"
    macs = params = 0
    for i, (cout, k, s) in enumerate(LAYERS):
        w = (rng.standard_normal((cout, cin, k, k)) * np.sqrt(2.0 / (cin * k * k))).astype(np.float32)
        b = np.zeros(cout, np.float32)
        inits += [numpy_helper.from_array(w, "W%d" % i), numpy_helper.from_array(b, "B%d" % i)]
        pad = (k - 1) // 2 if s == 1 else (0 if k == s else 1)
        side = (side + 2 * pad - k) // s + 1
        last = i == len(LAYERS) - 1
        y = "image_embeddings" if last else "c%d" % i
        nodes.append(helper.make_node("Conv", [x, "W%d" % i, "B%d" % i], [y if last else y + "_pre"],
                                      kernel_shape=[k, k], strides=[s, s], pads=[pad] * 4, dilations=[1, 1],
                                      group=1))
        if not last:
            nodes.append(helper.make_node("Relu", [y + "_pre"], [y]))
        macs += side * side * cout * cin * k * k
        params += w.size + b.size
        cin, x = cout, y
    assert (cin, side) == (256, 64), (cin, side)
    graph = helper.make_graph(nodes, "mobilesam_size_encoder",
                              [helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, S, S])],
                              [helper.make_tensor_value_info("image_embeddings", TensorProto.FLOAT,
                                                             [1, 256, 64, 64])], inits)
    m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="stagvio-bench")
    m.ir_version = 7
    onnx.checker.check_model(m)
    return m, params, macs


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(out, exist_ok=True)
    m, params, macs = mobilesam_size_encoder()
    path = os.path.join(out, "mobilesam_size_encoder.onnx")
    tmp = path + ".tmp"
    onnx.save(m, tmp)
    os.replace(tmp, path)  # complete or absent: jobs test for the file
    print("make_models.py: wrote %s (%.2f M parameters, %.1f G multiply-adds per 1024x1024 image; random weights, "
          "timing only)" % (path, params / 1e6, macs / 1e9))


if __name__ == "__main__":
    main()
