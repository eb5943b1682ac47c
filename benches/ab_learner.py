"""A/B of two navrl binaries' learner step: `navrl bench learner --json`, alternating binaries
(and their order) round by round; medians of step_ms and act_ms per config, as a table.

    python3 benches/ab_learner.py OLD_NAVRL NEW_NAVRL [ROUNDS] [CONFIGS, e.g. d3qn80x64rainbow80x64]

For a change that must not move the learner's speed (docs/SPEED.md)."""
import json, statistics, subprocess, sys
old, new = sys.argv[1], sys.argv[2]
rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 5
configs = [c for c in [("d3qn", "80x64", 40), ("rainbow", "80x64", 30), ("d3qn", "160x128", 6), ("rainbow", "160x128", 6)] if c[0]+c[1] in (sys.argv[4] if len(sys.argv) > 4 else "d3qn80x64rainbow80x64d3qn160x128rainbow160x128")]
res = {}
for r in range(rounds):
    for algo, size, steps in configs:
        order = [("old", old), ("new", new)] if r % 2 == 0 else [("new", new), ("old", old)]
        for name, b in order:
            out = subprocess.run([b, "bench", "learner", "--algo", algo, "--size", size, "--batch", "32", "--threads", "2",
                                  "--steps", str(steps), "--json"], capture_output=True, text=True, check=True).stdout
            j = json.loads(out.strip().splitlines()[-1])
            res.setdefault((algo, size, name), []).append((j["step_ms"], j["act_ms"]))
print("| net | input | step ms: old | step ms: new | ratio | act ms: old | act ms: new | ratio |")
print("|---|---|---:|---:|---:|---:|---:|---:|")
for algo, size, _ in configs:
    o, n = res[(algo, size, "old")], res[(algo, size, "new")]
    so, sn = statistics.median(x[0] for x in o), statistics.median(x[0] for x in n)
    ao, an = statistics.median(x[1] for x in o), statistics.median(x[1] for x in n)
    print(f"| {algo} | {size} | {so:.2f} | {sn:.2f} | {sn/so:.3f} | {ao:.3f} | {an:.3f} | {an/ao:.3f} |")
