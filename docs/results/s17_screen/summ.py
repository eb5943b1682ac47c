#!/usr/bin/env python3
"""Per seed: final checkpoint vs mean Q of the last 5 on obstacles_eval, circuit, unseen rooms."""
import json, os, sys
def rate(p):
    try: return json.load(open(p))['collision_pct']
    except Exception: return None
rows = []
for R in sys.argv[1:]:
    snaps = 'snaps' if os.path.isdir(R + '/snaps') else 'checkpoints'
    f = [rate(f'{R}/eval-{w}/eval.json') for w in ('obstacles_eval', 'circuit', 'procedural_obstacles_test')]
    e = [rate(f'{R}/ens5/eval.json') if not os.path.exists(f'{R}/ens5-obstacles_eval/eval.json') else rate(f'{R}/ens5-obstacles_eval/eval.json')]
    e += [rate(f'{R}/ens5-{w}/eval.json') for w in ('circuit', 'procedural_obstacles_test')]
    m = [rate(f'{R}/{snaps}/ep{ep}/eval-obstacles_eval/eval.json') for ep in (1500, 1400, 1300, 1200)]
    m = [x for x in m if x is not None]
    avg = round(sum(m + [f[0]]) / (len(m) + 1), 1) if m and f[0] is not None else None
    print(os.path.basename(R), 'final', f, 'ens5', e, 'members', m, 'avg', avg)
