"""``python -m navrl.bench``: env steps per second through Python against the same envs stepped
from Rust alone, for 1 and 8 envs.

The Python figure drives ``gymnasium.make("navrl/...")`` (one env, with Gymnasium's default
wrappers, reset when an episode ends) or a ``NavrlVectorEnv`` (N envs, same-step autoreset)
with pre-drawn random actions. The Rust figure steps the same ``VecEnv`` with random actions
from Rust, resetting ended episodes, as ``navrl bench env`` does. Rounds alternate (Python,
Rust, Python, ...) so that a machine busy with something else slows both alike; the medians
over rounds are reported, and their ratio. With ``--navrl PATH`` (or ``navrl`` on PATH) the
binary's own ``navrl bench env`` figure is printed beside.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import time

import gymnasium
import numpy as np

import navrl
from navrl.registration import ENV_IDS

WORLD_IDS = {world: env_id for env_id, world in ENV_IDS.items()}


def python_round_single(env, actions) -> float:
    """Steps/s of one Gymnasium env over `actions`, resetting when an episode ends."""
    env.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return len(actions) / (time.perf_counter() - t0)


def python_round_vector(venv, actions) -> float:
    """Steps/s (summed over the envs) of a vector env over the rows of `actions`."""
    venv.reset(seed=0)
    t0 = time.perf_counter()
    for row in actions:
        venv.step(row)
    return actions.size / (time.perf_counter() - t0)


def binary_figure(navrl_bin: str, args, n: int) -> float | None:
    """`navrl bench env`'s steps/s for n envs, or None when it fails."""
    cmd = [navrl_bin, "bench", "env", "--world", args.world, "--renderer", args.renderer, "--envs", str(n),
           "--threads", str(args.threads), "--steps", str(args.steps), "--json"]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, check=True, timeout=600).stdout
        return float(json.loads(out.strip().splitlines()[-1])["env_steps_per_s"])
    except (OSError, subprocess.SubprocessError, ValueError, KeyError, IndexError) as e:
        print(f"  ({' '.join(cmd)} failed: {e})", file=sys.stderr)
        return None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m navrl.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--world", default="obstacles", help="a navrl world (default obstacles)")
    p.add_argument("--envs", type=int, nargs="+", default=[1, 8], help="env counts to measure (default 1 8)")
    p.add_argument("--steps", type=int, default=10000, help="env steps per round (default 10000)")
    p.add_argument("--rounds", type=int, default=5, help="alternating rounds per side (default 5)")
    p.add_argument("--threads", type=int, default=0, help="worker threads of the vector env (0: one per core)")
    p.add_argument("--renderer", default="cpu", help="cpu, wgpu or auto (default cpu, as navrl bench env)")
    p.add_argument("--navrl", default=None, help="the navrl binary, for its own figure (default: navrl on PATH)")
    p.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    args = p.parse_args(argv)
    if args.steps < 1 or args.rounds < 1 or any(n < 1 for n in args.envs):
        p.error("--steps, --rounds and --envs must be at least 1")
    navrl_bin = args.navrl or shutil.which("navrl")
    rng = np.random.default_rng(0)
    results = []
    for n in args.envs:
        vec = navrl.NavrlVectorEnv(n, args.world, renderer=args.renderer, threads=args.threads)
        if n == 1:
            env_id = WORLD_IDS.get(args.world, "navrl/World-v0")
            kwargs = {} if env_id != "navrl/World-v0" else {"world": args.world}
            single = gymnasium.make(env_id, renderer=args.renderer, **kwargs)
            actions = rng.integers(0, single.action_space.n, size=args.steps).tolist()
            run_python = lambda: python_round_single(single, actions)  # noqa: E731
        else:
            rows = rng.integers(0, vec.single_action_space.n, size=(max(1, args.steps // n), n))
            run_python = lambda: python_round_vector(vec, rows)  # noqa: E731
        py, rs = [], []
        for r in range(args.rounds + 1):
            p_sps = run_python()
            steps, wall = vec.bench_rust(args.steps, seed=r)
            if r > 0:  # round 0 warms both up
                py.append(p_sps)
                rs.append(steps / wall)
        row = {
            "envs": n,
            "python_env_steps_per_s": statistics.median(py),
            "rust_env_steps_per_s": statistics.median(rs),
            "ratio": statistics.median(py) / statistics.median(rs),
            "python_rounds": py,
            "rust_rounds": rs,
        }
        if navrl_bin:
            row["navrl_bench_env_steps_per_s"] = binary_figure(navrl_bin, args, n)
        results.append(row)
        extra = f" | navrl bench env {row['navrl_bench_env_steps_per_s']:.0f}" if row.get("navrl_bench_env_steps_per_s") else ""
        print(
            f"{n} env(s), {args.world}, {vec.facts.width}x{vec.facts.height}, renderer {vec.facts.renderer}: "
            f"Python {row['python_env_steps_per_s']:.0f} env steps/s, Rust {row['rust_env_steps_per_s']:.0f} "
            f"= {100 * row['ratio']:.0f} % (medians of {args.rounds} alternating rounds){extra}"
        )
    if args.json:
        print(json.dumps({"bench": "python", "world": args.world, "steps": args.steps, "rounds": args.rounds,
                          "threads": args.threads, "renderer": args.renderer, "results": results}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
