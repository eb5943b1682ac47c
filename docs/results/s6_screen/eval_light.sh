#!/bin/bash
# Session-6 E2 evaluation (lighter than ../s5_screen/eval_run.sh, to fit the session): greedy on
# obstacles_eval (600 episodes) and circuit v2 (400), and 100 episodes of the training starts.
# (Noisy acting is left out: session 5 found it within a few points of greedy at these budgets.)
R=$1; B=${NAVRL:-navrl}
[ -f $R/eval-obstacles_eval/eval.json ] || $B eval --world obstacles_eval --checkpoint $R --out $R/eval-obstacles_eval > /dev/null 2>&1
[ -f $R/eval-circuit/eval.json ] || $B eval --world circuit --checkpoint $R --out $R/eval-circuit > /dev/null 2>&1
[ -f $R/eval-obstacles/eval.json ] || $B eval --world obstacles --episodes 100 --checkpoint $R --out $R/eval-obstacles > /dev/null 2>&1
