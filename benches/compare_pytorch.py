"""navrl vs PyTorch on the same learner step and acting, side by side, in one run.

    python3 benches/compare_pytorch.py [--navrl target/release/navrl] [--rounds 5] [--steps 20]
        [--threads 2] [--configs d3qn:80x64,rainbow:80x64,d3qn:160x128,rainbow:160x128] [--json]

Each round runs `navrl bench learner --json` and `benches/pytorch_bench.py --json` one after the
other for every config, so both see the same machine state; a round's ratio is navrl / PyTorch.
The report gives, per config, the median over rounds of each side's median step and act times
and the median of the per-round ratios (the issue's targets: step <= 0.7, act <= 0.5). Acting
is timed in a loop (evaluation) and as the first act after a learner step (training).
Needs `pip install torch safetensors`; the product itself never needs Python.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def last_json(out):
    for line in reversed(out.splitlines()):
        line = line.strip()
        if line.startswith("{"):
            return json.loads(line)
    raise RuntimeError(f"no JSON line in output:\n{out}")


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    return last_json(p.stdout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--navrl", default=os.path.join(HERE, "..", "target", "release", "navrl"))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--configs", default="d3qn:80x64,rainbow:80x64,d3qn:160x128,rainbow:160x128")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    configs = [c.split(":") for c in a.configs.split(",")]
    rows = {tuple(c): {"navrl": [], "torch": []} for c in configs}
    for r in range(a.rounds):
        for algo, size in configs:
            common = ["--algo", algo, "--size", size, "--threads", str(a.threads), "--steps", str(a.steps), "--json"]
            n = run([a.navrl, "bench", "learner", *common])
            t = run([sys.executable, os.path.join(HERE, "pytorch_bench.py"), *common])
            rows[(algo, size)]["navrl"].append(n)
            rows[(algo, size)]["torch"].append(t)
            print(f"round {r + 1}/{a.rounds} {algo} {size}: navrl step {n['step_ms']:.1f} ms act {n['act_ms']:.3f} ms "
                  f"after step {n['act_after_step_ms']:.3f} ms | torch step {t['step_ms']:.1f} ms act {t['act_ms']:.3f} ms "
                  f"after step {t['act_after_step_ms']:.3f} ms", file=sys.stderr)
    med = statistics.median
    report = []
    print(f"\n{'net':8} {'input':8} | {'navrl step':>10} {'torch step':>10} {'ratio':>6} | "
          f"{'navrl act':>9} {'torch act':>9} {'ratio':>6} | {'navrl 1st':>9} {'torch 1st':>9} {'ratio':>6}"
          f"   (ms, medians of {a.rounds} rounds, {a.threads} threads)")
    for (algo, size), v in rows.items():
        row, cols = {"algo": algo, "size": size, "threads": a.threads, "rounds": a.rounds}, []
        for name, fmt in (("step", "{:10.2f} {:10.2f} {:6.2f}"), ("act", "{:9.3f} {:9.3f} {:6.2f}"),
                          ("act_after_step", "{:9.3f} {:9.3f} {:6.2f}")):
            nv, tv = [x[f"{name}_ms"] for x in v["navrl"]], [x[f"{name}_ms"] for x in v["torch"]]
            cell = (med(nv), med(tv), med([x / y for x, y in zip(nv, tv)]))
            row[f"navrl_{name}_ms"], row[f"torch_{name}_ms"], row[f"{name}_ratio"] = cell
            cols.append(fmt.format(*cell))
        print(f"{algo:8} {size:8} | " + " | ".join(cols))
        report.append(row)
    if a.json:
        print(json.dumps({"bench": "compare_pytorch", "torch": rows[tuple(configs[0])]["torch"][0]["torch"], "results": report}))


if __name__ == "__main__":
    main()
