"""Writes tests/golden/{d3qn,rainbow}.safetensors: PyTorch's forward outputs, losses, gradients
and one Adam step of the whole networks on fixed weights and inputs; tests/suite/nn_golden.rs
checks navrl against them (1e-4 relative).

Run from the repository root:  python3 benches/pytorch_golden.py
(needs `pip install torch safetensors`; test-only, navrl itself never runs Python).
With --check-navrl DIR it instead loads a navrl-written online.safetensors from DIR and
prints PyTorch's mu-only outputs for the golden inputs (docs/PYTORCH.md).
"""
import os
import sys

import torch
from safetensors.torch import load_file, save_file

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from navrl_torch import NoisyLinear, QNet, loss_fn  # noqa: E402

# Small images (the Nature body's minimum is 36x36) but the full architecture: hidden 512,
# 51 atoms, goal features, all layers.
H, W, B, A, G = 36, 36, 3, 4, 2
LR, EPS = 1e-3, 1.5e-4


def golden(algo, seed):
    torch.manual_seed(seed)
    net = QNet(algo, 4, H, W, G, A, 512, 51, 0.5).double()
    obs = torch.rand(B, 4, H, W, dtype=torch.float64)
    goals = torch.rand(B, G, dtype=torch.float64) * 2 - 1
    actions = torch.tensor([1, 3, 0])
    weights = torch.tensor([1.0, 0.4, 0.7], dtype=torch.float64)
    if algo == "rainbow":
        targets = torch.softmax(torch.randn(B, 51, dtype=torch.float64), dim=1)
    else:
        targets = torch.tensor([0.3, -1.7, 2.5], dtype=torch.float64)
    # Parameters rounded to f32 so both sides start from the same numbers; compute in f64.
    with torch.no_grad():
        for p in net.parameters():
            p.copy_(p.float().double())
        for m in net.modules():
            if isinstance(m, NoisyLinear):
                m.epsilon_in.copy_(m.epsilon_in.float().double())
                m.epsilon_out.copy_(m.epsilon_out.float().double())
    obs, goals, targets = obs.float().double(), goals.float().double(), targets.float().double()
    out = net(obs, goals, noisy=True)
    per, loss = loss_fn(net, out, actions, targets, weights)
    loss.backward()
    t = {}
    for name, p in net.state_dict().items():
        t["param." + name] = p.float().contiguous()
    for name, p in net.named_parameters():
        t["grad." + name] = p.grad.float().contiguous()
    for name, m in net.named_modules():
        if isinstance(m, NoisyLinear):
            t["noise." + name + ".epsilon_in"] = m.epsilon_in.float()
            t["noise." + name + ".epsilon_out"] = m.epsilon_out.float()
    with torch.no_grad():
        t["out_mean"] = net(obs, goals, noisy=False).float().contiguous()
    opt = torch.optim.Adam(net.parameters(), lr=LR, eps=EPS)
    opt.step()
    for name, p in net.named_parameters():
        if name.startswith(("conv2.", "value.2.")):  # a subset keeps the committed file small
            t["adam1." + name] = p.detach().float().contiguous()
    t.update({
        "obs": obs.float(), "goals": goals.float(), "actions": actions.float(), "targets": targets.float(),
        "weights": weights.float(), "out": out.detach().float().contiguous(), "losses": per.detach().float(),
        "loss": loss.detach().float().reshape(1), "config": torch.tensor([H, W, B, A, G], dtype=torch.float32),
        "adam_lr_eps": torch.tensor([LR, EPS], dtype=torch.float32),
    })
    return t


def check_navrl(directory):
    """Loads navrl's online.safetensors + learner.json config into QNet and prints mu-only Q."""
    import json
    cfg = json.load(open(os.path.join(directory, "learner.json")))["net"]
    net = QNet(cfg["algo"], cfg["in_channels"], cfg["height"], cfg["width"], cfg["goal_features"],
               cfg["actions"], cfg["hidden"], cfg["atoms"], cfg["sigma0"])
    net.load_state_dict(load_file(os.path.join(directory, "online.safetensors")))
    g = torch.Generator().manual_seed(0)
    obs = torch.rand(2, cfg["in_channels"], cfg["height"], cfg["width"], generator=g)
    goals = torch.full((2, cfg["goal_features"]), 0.5)
    save_file({"obs": obs, "goals": goals, "out_mean": net(obs, goals, noisy=False).contiguous()},
              os.path.join(directory, "pytorch_outputs.safetensors"))
    print("wrote", os.path.join(directory, "pytorch_outputs.safetensors"))


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--check-navrl":
        check_navrl(sys.argv[2])
        sys.exit(0)
    out_dir = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "golden")
    os.makedirs(out_dir, exist_ok=True)
    for algo, seed in [("d3qn", 1), ("rainbow", 2)]:
        path = os.path.join(out_dir, algo + ".safetensors")
        save_file(golden(algo, seed), path)
        print("wrote", path, os.path.getsize(path), "bytes")
