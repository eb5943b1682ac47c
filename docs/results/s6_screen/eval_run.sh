#!/bin/bash
# As run in session 5: WORK is the folder with the screen configs and runs/, REPO the repository, NAVRL the binary.
# Evaluates one screen run under the session-5 protocol: greedy and noisy on obstacles_eval,
# greedy on the training starts (obstacles, 300 episodes) and on circuit v2.
R=$1; B=${NAVRL:-navrl}
cd "${REPO:-.}"  # the repository root
[ -f $R/eval-obstacles_eval/eval.json ] || $B eval --world obstacles_eval --checkpoint $R --out $R/eval-obstacles_eval > /dev/null 2>&1
[ -f $R/eval-obstacles_eval-noisy/eval.json ] || $B eval --world obstacles_eval --checkpoint $R --act noisy --out $R/eval-obstacles_eval-noisy > /dev/null 2>&1
[ -f $R/eval-obstacles/eval.json ] || $B eval --world obstacles --episodes 300 --checkpoint $R --out $R/eval-obstacles > /dev/null 2>&1
[ -f $R/eval-circuit/eval.json ] || $B eval --world circuit --checkpoint $R --out $R/eval-circuit > /dev/null 2>&1
