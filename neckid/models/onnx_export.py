"""Optional ONNX export of an ``mlp`` model folder (needs the ``onnx`` extra).

The graph is built from the folder's numpy weights with ``onnx.helper`` (no
torch exporter): input ``inputs`` (N, len(architecture.inputs)) float32 in
dataset units (deg, kg), output ``outputs`` (N, 3) float32 motor angles in rad
(or the pose for forward models with raw orientation). The orientation encoding,
scaling and output scaling are graph nodes, so the graph is the whole model.
Checked against onnxruntime in the tests (float32: agreement to about 1e-5).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from neckid.errors import ConfigError

__all__ = ["export_onnx"]

_ACT = {"tanh": "Tanh", "logistic": "Sigmoid", "elu": "Elu", "relu": "Relu"}


def export_onnx(folder: str | Path, path: str | Path, opset: int = 17) -> Path:
    """Write ``path`` (an ONNX model) from a verified ``mlp`` model folder."""
    try:
        import onnx
        from onnx import TensorProto, helper, numpy_helper
    except ImportError:  # pragma: no cover - optional extra
        raise ConfigError("ONNX export needs the onnx package: pip install 'neckid[onnx]'") from None
    from neckid.models.folder import read_mlp_folder

    mf, ws, bs, sc = read_mlp_folder(folder)
    arch = mf.config["architecture"]
    if arch["direction"] == "forward" and arch["orientation_encoding"] != "raw":
        raise ConfigError(f"ONNX export: a forward model with {arch['orientation_encoding']} "
                          f"orientation needs atan2, which ONNX lacks; export a raw-orientation model")
    inits, nodes = [], []

    def const(name: str, value) -> str:
        inits.append(numpy_helper.from_array(np.asarray(value, dtype=np.float32), name))
        return name

    def node(op: str, inputs: list[str], name: str, **attrs) -> str:
        nodes.append(helper.make_node(op, inputs, [name], name=name, **attrs))
        return name

    inputs = list(arch["inputs"])
    split = [f"col_{n}" for n in inputs]
    nodes.append(helper.make_node("Split", ["inputs", "split_ones"], split, axis=1, name="split"))
    inits.append(numpy_helper.from_array(np.ones(len(inputs), dtype=np.int64), "split_ones"))
    cols = []
    enc = arch["orientation_encoding"]
    for n, c in zip(inputs, split):
        if n == "inclination_deg" and enc == "tilt":  # (alpha cos beta, alpha sin beta)
            r = node("Mul", [split[inputs.index("orientation_deg")],
                             const("deg2rad", math.pi / 180.0)], "ori_rad")
            cols += [node("Mul", [c, node("Cos", [r], "ori_cos")], "tilt_x"),
                     node("Mul", [c, node("Sin", [r], "ori_sin")], "tilt_y")]
        elif n == "orientation_deg":
            if enc == "tilt":
                continue
            if enc == "sincos":
                r = node("Mul", [c, const("deg2rad", math.pi / 180.0)], "ori_rad")
                cols += [node("Sin", [r], "ori_sin"), node("Cos", [r], "ori_cos")]
            else:  # wrap into [0, 360): x - 360 floor(x / 360)
                q = node("Floor", [node("Div", [c, const("c360", 360.0)], "ori_q")], "ori_fq")
                cols.append(node("Sub", [c, node("Mul", [q, "c360"], "ori_m")], "ori_wrapped"))
        else:
            cols.append(c)
    h = node("Concat", cols, "features", axis=1)
    h = node("Sub", [h, const("x_mean", sc["x_mean"])], "centred")
    h = node("Div", [h, const("x_scale", sc["x_scale"])], "scaled")
    last = len(ws) - 1
    for i, (w, b) in enumerate(zip(ws, bs)):
        h = node("MatMul", [h, const(f"W{i}", w)], f"mm{i}")
        h = node("Add", [h, const(f"b{i}", b)], f"lin{i}")
        if i < last:
            h = node(_ACT[arch["activation"]], [h], f"act{i}")
    h = node("Mul", [h, const("y_scale", sc["y_scale"])], "unscaled")
    nodes.append(helper.make_node("Add", [h, const("y_mean", sc["y_mean"])], ["outputs"], name="out"))
    graph = helper.make_graph(
        nodes, f"neckid-mlp-{mf.checksum[:12]}",
        [helper.make_tensor_value_info("inputs", TensorProto.FLOAT, ["N", len(inputs)])],
        [helper.make_tensor_value_info("outputs", TensorProto.FLOAT, ["N", len(arch["outputs"])])],
        initializer=inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", opset)],
                              producer_name="neckid")
    model.doc_string = (f"neckid mlp, neck {mf.config['geometry']['name']}, "
                        f"folder checksum {mf.checksum}; inputs {inputs}, outputs {arch['outputs']}")
    onnx.checker.check_model(model)
    path = Path(path)
    path.write_bytes(model.SerializeToString())
    return path
