#!/usr/bin/env python3
"""Session 9: per-seed evaluation rates of screen runs and the mean over seeds (with 3 seeds the
IQM is the mean; navrl report computes the bootstrap intervals). Usage: table.py RUN_DIR..."""
import csv, json, sys, collections, os
cols = {"obstacles_eval": "collision_pct", "circuit": "collision_pct", "obstacles": "collision_pct",
        "procedural_obstacles_test": "collision_pct", "procedural_obstacles_test-training": "collision_pct",
        "navigation_same": "goal_pct", "navigation_eval": "goal_pct", "procedural_navigation_test": "goal_pct",
        "procedural_navigation_test_strict": "goal_pct", "procedural_navigation_test-training": "goal_pct"}
arms = collections.defaultdict(list)
for r in sys.argv[1:]:
    row = {}
    for e, k in cols.items():
        p = f"{r}/eval-{e}/eval.json"
        if os.path.exists(p):
            d = json.load(open(p)); row[e] = d[k]
            if k == "goal_pct": row[e + " coll"] = d["collision_pct"]
    eps = list(csv.DictReader(open(f"{r}/episodes.csv")))[-400:]
    col = [x for x in eps if x["collided"] == "1"]
    row["train coll% (last 400)"] = 100 * len(col) / max(1, len(eps))
    row["train coll in fov%"] = 100 * sum(x["collision_in_fov"] == "1" for x in col) / max(1, len(col))
    row["train len"] = sum(int(x["length"]) for x in eps) / max(1, len(eps))
    arm = os.path.basename(r).rsplit("-s", 1)[0]
    arms[arm].append((os.path.basename(r), row))
for arm, rows in arms.items():
    keys = [k for k in rows[0][1]]
    print(f"## {arm}")
    print("run | " + " | ".join(keys))
    for n, row in rows:
        print(n + " | " + " | ".join(f"{row.get(k, float('nan')):.1f}" for k in keys))
    if len(rows) > 1:
        print("mean | " + " | ".join(f"{sum(r[1].get(k, 0) for r in rows) / len(rows):.1f}" for k in keys))
