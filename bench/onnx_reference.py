#!/usr/bin/env python3
"""Speed reference for the doorstep U-Net: rebuild the same network in ONNX
from the shipped safetensors weights and time it in ONNX Runtime.

    python3 -m venv venv && venv/bin/pip install numpy onnx onnxruntime
    venv/bin/python bench/onnx_reference.py models/segmenter [threads]

Mirrors crates/perception/src/segment/unet.rs (inference: batch norm with the
running statistics, bilinear half-pixel up-sampling). Prints ms per 256x256
frame (network only; the Rust number in docs/segmenter.md includes resizing).
"""
import json
import struct
import sys
import time

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper

EPS = 1e-5


def read_safetensors(path):
    raw = open(path, "rb").read()
    n = struct.unpack("<Q", raw[:8])[0]
    header = json.loads(raw[8 : 8 + n])
    out = {}
    for k, v in header.items():
        if k == "__metadata__":
            continue
        a, b = v["data_offsets"]
        out[k] = np.frombuffer(raw[8 + n + a : 8 + n + b], dtype=np.float32).reshape(v["shape"])
    return out


def build(weights, spec):
    nodes, inits = [], []
    counter = [0]

    def name(p):
        counter[0] += 1
        return f"{p}_{counter[0]}"

    def const(arr, p):
        n = name(p)
        inits.append(numpy_helper.from_array(np.asarray(arr, dtype=np.float32), n))
        return n

    def conv_bn_relu(x, key, stride=1):
        w = weights[f"{key}.conv.weight"]
        g, b = weights[f"{key}.bn.gamma"], weights[f"{key}.bn.beta"]
        m, v = weights[f"{key}.bn.running_mean"], weights[f"{key}.bn.running_var"]
        # Fold batch norm into the convolution, as any deployment would.
        k = g / np.sqrt(v + EPS)
        wf, bf = w * k[:, None, None, None], b - m * k
        y = name("conv")
        nodes.append(helper.make_node("Conv", [x, const(wf, "w"), const(bf, "b")], [y],
                                      pads=[1, 1, 1, 1], strides=[stride, stride]))
        z = name("relu")
        nodes.append(helper.make_node("Relu", [y], [z]))
        return z

    def conv1x1(x, key):
        y = name("conv1")
        nodes.append(helper.make_node("Conv", [x, const(weights[f"{key}.weight"], "w"),
                                               const(weights[f"{key}.bias"], "b")], [y]))
        return y

    def pool(x):
        y = name("pool")
        nodes.append(helper.make_node("MaxPool", [x], [y], kernel_shape=[2, 2], strides=[2, 2]))
        return y

    def up(x, h, w, c):
        y = name("up")
        sizes = inits.append(numpy_helper.from_array(np.array([1, c, h, w], dtype=np.int64), y + "_s"))
        nodes.append(helper.make_node("Resize", [x, "", "", y + "_s"], [y], mode="linear",
                                      coordinate_transformation_mode="half_pixel"))
        return y

    def cat(a, b):
        y = name("cat")
        nodes.append(helper.make_node("Concat", [a, b], [y], axis=1))
        return y

    H, W = spec["input_height"], spec["input_width"]
    c = spec["base_channels"]
    f = spec["full_res_channels"]
    scale = spec.get("full_res_scale", 1)
    x = "input"
    full = conv_bn_relu(x, "full", scale) if f > 0 else None
    if full is not None and spec.get("full_res_depth", 1) == 2:
        full = conv_bn_relu(full, "full_refine")
    if scale == 2:
        # The trunk reads the frame halved by [1, 3, 3, 1] / 8 (image_ops::shrink2x_planar),
        # here a depthwise stride-2 convolution. Its edges are zero-padded rather than
        # renormalised: this graph is a timing reference, not a second implementation.
        taps = np.array([1, 3, 3, 1], dtype=np.float32) / 8
        k = np.tile(np.outer(taps, taps)[None, None], (3, 1, 1, 1)).astype(np.float32)
        half = name("half")
        nodes.append(helper.make_node("Conv", [x, const(k, "shrink2x")], [half], group=3,
                                      kernel_shape=[4, 4], pads=[1, 1, 1, 1], strides=[2, 2]))
        x = half
    s1 = conv_bn_relu(conv_bn_relu(x, "stem", 2), "enc1")
    s2 = conv_bn_relu(conv_bn_relu(pool(s1), "enc2a"), "enc2b")
    s3 = conv_bn_relu(conv_bn_relu(pool(s2), "enc3a"), "enc3b")
    b = conv_bn_relu(conv_bn_relu(pool(s3), "bott_a"), "bott_b")
    d3 = conv_bn_relu(cat(up(b, H // 8, W // 8, 8 * c), s3), "dec3")
    d2 = conv_bn_relu(cat(up(d3, H // 4, W // 4, 4 * c), s2), "dec2")
    d1 = conv_bn_relu(cat(up(d2, H // 2, W // 2, 2 * c), s1), "dec1")
    top = cat(up(d1, H, W, c), full) if full is not None else d1
    hid = name("relu")
    nodes.append(helper.make_node("Relu", [conv1x1(top, "head_hidden")], [hid]))
    if spec.get("head_depth", 1) == 2:
        hid = conv_bn_relu(hid, "head_refine")
    logits = conv1x1(hid, "head_out")
    if full is None:
        logits = up(logits, H, W, len(spec["classes"]))
    nodes.append(helper.make_node("ArgMax", [logits], ["labels"], axis=1, keepdims=0))
    graph = helper.make_graph(
        nodes, "doorstep_unet",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, scale * H, scale * W])],
        [helper.make_tensor_value_info("labels", TensorProto.INT64, [1, H, W])],
        inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    onnx.checker.check_model(model)
    return model


def main():
    model_dir = sys.argv[1] if len(sys.argv) > 1 else "models/segmenter"
    threads = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    spec = json.load(open(f"{model_dir}/segmenter.json"))
    weights = read_safetensors(f"{model_dir}/segmenter.safetensors")
    model = build(weights, spec)
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(model.SerializeToString(), opts, providers=["CPUExecutionProvider"])
    s = spec.get("full_res_scale", 1)
    H, W = s * spec["input_height"], s * spec["input_width"]
    x = (np.random.default_rng(0).random((1, 3, H, W), dtype=np.float32) - 0.5)
    for _ in range(3):
        sess.run(None, {"input": x})
    n = 20
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        sess.run(None, {"input": x})
    wall = (time.perf_counter() - t0) * 1e3 / n
    cpu = (time.process_time() - c0) * 1e3 / n
    print(json.dumps({"onnxruntime": ort.__version__, "threads": threads, "input": [W, H],
                      "ms_per_frame_wall": round(wall, 2), "ms_per_frame_cpu": round(cpu, 2)}))


if __name__ == "__main__":
    main()
