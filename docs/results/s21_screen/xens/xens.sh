#!/bin/bash
# Session 21: the final checkpoints of independently trained runs acting as one agent
# (`navrl eval --checkpoint A B C`: the argmax of their mean Q, or with --ensemble-rule vote a
# majority of their greedy actions). Runs: session 19's σ0 = 1.0 Rainbow at 50 000 env steps,
# docs/results/s19_screen/sectors_obs_mirror_scale4_rainbow_sigma1.toml, seeds 1-6.
# usage: xens.sh NAME RULE WORLD RUN...   (writes NAME-RULE-WORLD/eval.json)
N=$1; RULE=$2; W=$3; shift 3
O=$N-$RULE-$W
[ -f $O/eval.json ] || navrl eval --world $W --checkpoint "$@" --ensemble-rule $RULE --out $O > $O.log 2>&1
python3 -c "import json; d = json.load(open('$O/eval.json')); print('$N $RULE $W', round(d['collision_pct'], 1), [round(x, 1) for x in d['collision_ci95']], [round(s['collision_pct']) for s in d['per_start']])"
# A123: R=runs/sectors_obs_mirror_scale4_rainbow_sigma1; ./xens.sh A123 mean-q obstacles_eval $R-s1 $R-s2 $R-s3
# B456: the same with $R-s4 $R-s5 $R-s6; both again with vote.
