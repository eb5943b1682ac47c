#!/bin/bash
# Session 17: copies the raw outputs (no checkpoints, no trajectories) from /work/s17 into this folder.
# Runs: config, episodes, summary, diagnostics, the final checkpoint's evaluations (eval-*/);
# ensembles and single snapshots under <run>/checkpoints/ (where navrl report does not pool them).
S=/work/s17
cp_eval() { [ -f $1/eval.json ] && mkdir -p $2 && cp $1/eval.json $2/; }
for s in 11 12 13; do bash ../s9_screen/collect.sh $S/runs/navrl_obstacles_snap100-s$s; done
for R in $S/runs/navrl_obstacles_snap100-s{9,10,11,12,13} $S/runs/navrl_obstacles-s7; do
  n=$(basename $R); mkdir -p $n/checkpoints
  for e in $R/eval-*; do [ -f $e/eval.json ] && [ ! -f ../s16_screen/$n/$(basename $e)/eval.json ] && cp_eval $e $n/$(basename $e); done
  for e in $R/ens5-*; do cp_eval $e $n/checkpoints/$(basename $e); done
  for c in $R/checkpoints/ep* $R/snaps/ep*; do for e in $c/eval-*; do cp_eval $e $n/checkpoints/$(basename $c)/$(basename $e); done; done
done
for s in 9 10; do cp_eval $S/avg/swa5-s$s-eval-obstacles_eval swa5-s$s/eval-obstacles_eval; done
for R in /work/s15/runs/sectors_navproc_prox100k_s24-s{1,2,3} /work/s13/runs/sectors_navproc_prox100k-s1 /work/s14/runs/sectors_navproc_prox100k-s2; do
  for e in $R/ens2-*; do cp_eval $e nav_ens2/$(basename $R)/$(basename $e); done; done
