#!/bin/bash
# obstacles_eval of an ensemble: OUT CKPT...
OUT=$1; shift
[ -f $OUT/eval.json ] || nice -n 19 /work/s16/navrl_ens eval --world obstacles_eval --checkpoint "$@" --out $OUT > $OUT.log 2>&1
python3 -c "import json; e=json.load(open('$OUT/eval.json')); print('$OUT', round(e['collision_pct'],1), e['collision_ci95'])"
