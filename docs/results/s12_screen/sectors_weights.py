#!/usr/bin/env python3
"""Session 12: first-layer column norms of an exported Q-network (navrl export --onnx), per input group:
the conv features and each vector feature (goal d, goal θ, then the range sectors). Needs `pip install onnx numpy`.
Usage: sectors_weights.py MODEL.onnx VECTOR_FEATURES"""
import sys
import numpy as np
import onnx
from onnx import numpy_helper

model, nv = sys.argv[1], int(sys.argv[2])
weights = {t.name: numpy_helper.to_array(t) for t in onnx.load(model).graph.initializer}
for name in ("value.0.weight", "advantage.0.weight"):
    norms = np.linalg.norm(weights[name], axis=0)
    conv, vec = norms[:-nv], norms[-nv:]
    fan_in = norms.size
    init = np.sqrt(weights[name].shape[0] / 3.0) / np.sqrt(fan_in)  # uniform ±1/sqrt(fan_in)
    print(f"{name}: init column norm {init:.3f}; conv median {np.median(conv):.3f}, p90 {np.percentile(conv, 90):.3f}; "
          f"vector {' '.join(f'{v:.3f}' for v in vec)}")
