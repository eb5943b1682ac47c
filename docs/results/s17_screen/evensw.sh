#!/bin/bash
# An ensemble's evaluation on one world: WORLD OUT CKPT... (procedural_obstacles_test and
# circuit play their whole fixed list; obstacles_eval its 600 episodes).
W=$1; OUT=$2; shift 2
[ -f $OUT/eval.json ] || nice -n 19 /work/s17/navrl eval --world $W --checkpoint "$@" --out $OUT > $OUT.log 2>&1
python3 -c "import json; e=json.load(open('$OUT/eval.json')); print('$OUT', round(e['collision_pct'],1), e['collision_ci95'], e['episodes'])"
