"""Checks an ONNX model written by `navrl export` against navrl's own outputs (docs/ONNX.md).

    python3 benches/onnx_check.py MODEL.onnx IO.safetensors

IO holds the inputs `depth` [B, C, H, W] (and `goal` [B, G] for navigation agents) and navrl's
outputs on them: `q` [B, A] and, for Rainbow, `distribution` [B, A, atoms]. The model runs in
onnxruntime; every output must agree with navrl's to 1e-4. Exits 1 on a mismatch.
"""
import sys

import numpy as np
import onnxruntime as ort
from safetensors.numpy import load_file

TOLERANCE = 1e-4


def main():
    model, io_path = sys.argv[1], sys.argv[2]
    io = load_file(io_path)
    session = ort.InferenceSession(model, providers=["CPUExecutionProvider"])
    names = [i.name for i in session.get_inputs()]
    feeds = {"depth": io["depth"]}
    if "goal" in names:
        feeds["goal"] = io["goal"]
    outputs = dict(zip([o.name for o in session.get_outputs()], session.run(None, feeds)))
    worst = 0.0
    pairs = [("q_values", "q")] + ([("distribution", "distribution")] if "distribution" in outputs else [])
    for out, ref in pairs:
        err = float(np.max(np.abs(outputs[out] - io[ref])))
        print(f"{out}: shape {list(outputs[out].shape)}, max |onnx - navrl| = {err:.3g}")
        worst = max(worst, err)
    if "distribution" in outputs:
        sums = outputs["distribution"].sum(axis=2)
        print(f"distribution: sums within {float(np.max(np.abs(sums - 1))):.3g} of 1")
    if worst > TOLERANCE:
        print(f"MISMATCH: {worst} > {TOLERANCE}")
        sys.exit(1)
    print("ok: the ONNX model computes navrl's outputs")


if __name__ == "__main__":
    main()
