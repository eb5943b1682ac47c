#!/usr/bin/env python3
"""Validation against test, checkpoint by checkpoint: for each run directory given, every
snapshot's (checkpoints/epN/) and the final checkpoint's obstacles_val and obstacles_eval collision
rates, the checkpoint `navrl select` chose (select-obstacles_val.json) and the Spearman rank
correlation of the two rates over the run's checkpoints that had learned something (validation
below 90 %)."""
import json, os, sys

def rate(d, world):
    p = os.path.join(d, f'eval-{world}', 'eval.json')
    return json.load(open(p))['collision_pct'] if os.path.exists(p) else None

def ranks(xs):
    order = sorted(range(len(xs)), key=lambda i: xs[i])
    r = [0.0] * len(xs)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and xs[order[j + 1]] == xs[order[i]]:
            j += 1
        for k in range(i, j + 1):
            r[order[k]] = (i + j) / 2
        i = j + 1
    return r

def spearman(a, b):
    ra, rb = ranks(a), ranks(b)
    n = len(a)
    ma, mb = sum(ra) / n, sum(rb) / n
    cov = sum((x - ma) * (y - mb) for x, y in zip(ra, rb))
    va = sum((x - ma) ** 2 for x in ra) ** 0.5
    vb = sum((y - mb) ** 2 for y in rb) ** 0.5
    return cov / (va * vb) if va and vb else float('nan')

for run in sys.argv[1:]:
    ck = os.path.join(run, 'checkpoints')
    snaps = sorted((int(n[2:]), os.path.join(ck, n)) for n in os.listdir(ck) if n.startswith('ep') and n[2:].isdigit())
    rows = [(f'ep{e}', rate(d, 'obstacles_val'), rate(d, 'obstacles_eval')) for e, d in snaps]
    rows.append(('final', rate(run, 'obstacles_val'), rate(run, 'obstacles_eval')))
    sel = os.path.join(run, 'select-obstacles_val.json')
    chosen = None
    if os.path.exists(sel):
        s = json.load(open(sel))
        c = s['candidates'][s['chosen']]['checkpoint'].rstrip('/')
        chosen = 'final' if c == s['candidates'][-1]['checkpoint'].rstrip('/') else os.path.basename(c)
    print(os.path.basename(run.rstrip('/')))
    for name, v, t in rows:
        mark = '  <- chosen' if name == chosen else ''
        print(f'  {name:>7}  val {"-" if v is None else f"{v:5.1f}"}  test {"-" if t is None else f"{t:5.1f}"}{mark}')
    both = [(v, t) for _, v, t in rows if v is not None and t is not None and v < 90]
    if len(both) >= 3:
        print(f'  Spearman (val < 90 %, n={len(both)}): {spearman([v for v, _ in both], [t for _, t in both]):.2f}')
