"""Loads a navrl run's online network into PyTorch and prints its Q-values (docs/PYTORCH.md).

    python3 benches/load_checkpoint.py RUN [--out q.safetensors]

RUN is a run directory (its newest checkpoint is used) or a checkpoint's learner directory.
The observation is random here; a robot-side node feeds the normalised depth stack instead
(docs/PYTORCH.md, "Inputs"). With --out the inputs and Q-values are saved for comparison.
"""
import argparse
import json
import os
import sys

import torch
from safetensors.torch import load_file, save_file

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from navrl_torch import QNet  # noqa: E402  (benches/navrl_torch.py)


def learner_dir(path):
    """RUN/checkpoints/latest/agent/learner, or `path` itself if it holds learner.json."""
    if os.path.exists(os.path.join(path, "learner.json")):
        return path
    return os.path.join(path, "checkpoints", "latest", "agent", "learner")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("--out")
    ap.add_argument("--batch", type=int, default=3)
    args = ap.parse_args()

    d = learner_dir(args.run)
    net_cfg = json.load(open(os.path.join(d, "learner.json")))["net"]
    net = QNet(**net_cfg)                                   # learner.json's `net` = the constructor's arguments
    net.load_state_dict(load_file(os.path.join(d, "online.safetensors")))  # strict: exactly navrl's tensors
    net.eval()

    g = torch.Generator().manual_seed(0)
    obs = torch.rand(args.batch, net_cfg["in_channels"], net_cfg["height"], net_cfg["width"], generator=g)
    goals = torch.rand(args.batch, net_cfg["goal_features"], generator=g)
    q = net.q_values(obs, goals)                            # [batch, actions]: mu weights, as navrl evaluates
    print("greedy actions:", q.argmax(dim=1).tolist())
    if args.out:
        save_file({"obs": obs.contiguous(), "goals": goals.contiguous(), "q": q.contiguous()}, args.out)
        print("wrote", args.out)


if __name__ == "__main__":
    main()
