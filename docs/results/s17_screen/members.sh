#!/bin/bash
# session 17: obstacles_eval of each single snapshot an ensemble of 5 is built from (ep1500 ... ep1200),
# to compare the ensemble with its members' average; waits until seed 12 has been evaluated (a free core)
cd /work/s17
until [ -f runs/navrl_obstacles_snap100-s12/eval-procedural_obstacles_test/eval.json ]; do sleep 30; done
for s in 9 10 11 12 13; do R=runs/navrl_obstacles_snap100-s$s
  until grep -q '"stopped": "budget"' $R/summary.json 2>/dev/null; do sleep 30; done
  for e in 1500 1400 1300 1200; do C=$R/checkpoints/ep$e
    [ -f $C/eval-obstacles_eval/eval.json ] || nice -n 19 ./navrl eval --world obstacles_eval --checkpoint $C > $C-eval.log 2>&1
    python3 -c "import json; print('$C', json.load(open('$C/eval-obstacles_eval/eval.json'))['collision_pct'])"
  done; done
