#!/usr/bin/env python3
"""Copies the final checkpoints' and the last-5 ensembles' eval.json of seeds 7, 9-13 into
navrl_obstacles_seeds7-13/, relabelled as one agent, for `navrl report --eval` (IQM over seeds)."""
import json, os
S = '/work/s17/runs'
runs = ['navrl_obstacles-s7'] + [f'navrl_obstacles_snap100-s{s}' for s in (9, 10, 11, 12, 13)]
for r in runs:
    for w in ('obstacles_eval', 'circuit', 'procedural_obstacles_test'):
        ens = f'{S}/{r}/ens5' if (w == 'obstacles_eval' and not os.path.exists(f'{S}/{r}/ens5-{w}')) else f'{S}/{r}/ens5-{w}'
        for src, name in ((f'{S}/{r}/eval-{w}', f'eval-{w}'), (ens, f'eval-{w}-ensemble5')):
            p = f'{src}/eval.json'
            if not os.path.exists(p):
                continue
            e = json.load(open(p))
            e['agent'] = 'navrl_obstacles (seeds 7, 9-13)'
            out = f'navrl_obstacles_seeds7-13/{r}/{name}'
            os.makedirs(out, exist_ok=True)
            json.dump(e, open(f'{out}/eval.json', 'w'), indent=2)
