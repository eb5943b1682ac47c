#!/bin/bash
# WORLD CKPT_DIR: evaluate a weight-averaged checkpoint into CKPT_DIR-eval-WORLD
W=$1; C=$2; O=$C-eval-$W
[ -f $O/eval.json ] || nice -n 19 /work/s17/navrl eval --world $W --checkpoint $C --out $O > $O.log 2>&1
python3 -c "import json; e=json.load(open('$O/eval.json')); print('$O', round(e['collision_pct'],1), [round(x,1) for x in e['collision_ci95']], e['episodes'])"
