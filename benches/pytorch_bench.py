"""Times PyTorch (CPU) on the same learner step and acting as `navrl bench learner`.

    python3 benches/pytorch_bench.py [--algo d3qn|rainbow] [--size 80x64] [--batch 32] [--threads 2] [--steps 10] [--json]

Step = reset_noise, double-DQN bootstrap on s' (online + target forwards, no grad), targets
(Rainbow: a vectorised C51 projection), forward on s, loss, backward, Adam, soft update
(torch._foreach_lerp_). Act = the online net's forward at batch 1 under no_grad
(noisy for Rainbow, as when acting during training), timed twice: in a loop after 30
untimed acts (`act_ms`), and once right after each timed step (`act_after_step_ms`, acting
as in training, with the weights pushed out of the caches by the step). Medians, milliseconds.
"""
import argparse
import json
import os
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from navrl_torch import QNet, loss_fn  # noqa: E402


def project(support, probs, rewards, discounts):
    """C51 projection of r + gamma^k z onto the support (vectorised, for timing only)."""
    vmin, vmax = support[0].item(), support[-1].item()
    n = support.shape[0]
    dz = (vmax - vmin) / (n - 1)
    tz = (rewards[:, None] + discounts[:, None] * support[None, :]).clamp(vmin, vmax)
    b = (tz - vmin) / dz
    lo, up = b.floor().long(), b.ceil().long()
    m = torch.zeros_like(probs)
    eq = (lo == up).to(probs.dtype)
    m.scatter_add_(1, lo, probs * (up.to(probs.dtype) - b + eq))
    m.scatter_add_(1, up, probs * (b - lo.to(probs.dtype)))
    return m


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--algo", default="d3qn")
    ap.add_argument("--size", default="80x64")
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    w, h = map(int, a.size.split("x"))
    b = a.batch
    online = QNet(a.algo, 4, h, w, 0, 10)
    target = QNet(a.algo, 4, h, w, 0, 10)
    target.load_state_dict(online.state_dict())
    opt = torch.optim.Adam(online.parameters(), lr=0.00025, eps=1.5e-4)
    tau = 0.001
    obs, next_obs = torch.rand(b, 4, h, w), torch.rand(b, 4, h, w)
    actions = torch.arange(b) % 10
    rewards, discounts = torch.rand(b) - 0.5, torch.full((b,), 0.99)
    weights = 0.5 + 0.5 * torch.rand(b)
    support = torch.linspace(-10, 10, 51)
    rainbow = a.algo == "rainbow"
    op, tp = list(online.parameters()), list(target.parameters())

    def step():
        online.reset_noise()
        with torch.no_grad():
            target.reset_noise()
            qo = online(next_obs)
            if rainbow:
                astar = (qo.exp() * support).sum(2).argmax(1)
                p = target(next_obs).exp()[torch.arange(b), astar]
                tgt = project(support, p, rewards, discounts)
            else:
                astar = qo.argmax(1)
                tgt = rewards + discounts * target(next_obs)[torch.arange(b), astar]
        out = online(obs)
        _, loss = loss_fn(online, out, actions, tgt, weights)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        with torch.no_grad():
            torch._foreach_lerp_(tp, op, tau)

    def median(ts):
        return sorted(ts)[len(ts) // 2]

    def timed(reps, f):
        ts = []
        for _ in range(reps):
            t = time.perf_counter()
            f()
            ts.append((time.perf_counter() - t) * 1e3)
        return median(ts)

    for _ in range(2):
        step()
    o1 = obs[:1]

    def act():
        with torch.no_grad():
            online(o1, noisy=rainbow)

    # As navrl bench learner: one act timed right after each timed step (acting in training,
    # weights out of the caches), then acting in a loop after 30 untimed acts.
    step_ts, act_after_ts = [], []
    for _ in range(a.steps):
        step_ts.append(timed(1, step))
        act_after_ts.append(timed(1, act))
    step_ms, act_after_step_ms = median(step_ts), median(act_after_ts)
    for _ in range(30):
        act()
    act_ms = timed(30, act)
    with torch.no_grad():
        fwd_ms = timed(10, lambda: online(obs, noisy=rainbow))
    print(f"pytorch {torch.__version__} {a.algo} {w}x{h} batch {b} threads {a.threads}: "
          f"step {step_ms:.2f} ms, forward b={b} {fwd_ms:.2f} ms, act b=1 {act_ms:.3f} ms "
          f"(first after a step {act_after_step_ms:.3f} ms)")
    if a.json:
        print(json.dumps({"bench": "pytorch_learner", "torch": torch.__version__, "algo": a.algo, "width": w,
                          "height": h, "batch": b, "threads": a.threads, "step_ms": step_ms,
                          "forward_batch_ms": fwd_ms, "act_ms": act_ms, "act_after_step_ms": act_after_step_ms}))


if __name__ == "__main__":
    main()
