#!/bin/bash
# session 17: nav runs' latest + previous checkpoints (87-100 episodes apart) as a 2-member ensemble
for R in "$@"; do C=$R/checkpoints
  for w in procedural_navigation_test_strict navigation_same navigation_eval; do O=$R/ens2-$w
    [ -f $O/eval.json ] || nice -n 19 /work/s17/navrl eval --world $w --checkpoint $C/latest $C/previous --out $O > $O.log 2>&1
    python3 -c "import json; e=json.load(open('$O/eval.json')); f=json.load(open('$R/eval-$w/eval.json')); print('$O', e['goal_pct'], [round(x,1) for x in e['goal_ci95']], 'final', f['goal_pct'])"
  done; done
