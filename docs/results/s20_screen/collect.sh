#!/bin/bash
# Copies a run's raw outputs (no checkpoints, no trajectories) into the current folder: config,
# episodes, summary, diagnostics, every eval.json of the run and of its snapshots
# (checkpoints/epN/eval-*/), and navrl select's select-*.json.
# Usage: collect.sh RUN_DIR...
for r in "$@"; do
  n=$(basename $r); mkdir -p $n
  cp $r/config.toml $r/episodes.csv $r/summary.json $n/ 2>/dev/null
  [ -f $r/diagnostics.csv ] && cp $r/diagnostics.csv $n/
  cp $r/select-*.json $n/ 2>/dev/null
  for e in $r/eval-* $r/checkpoints/ep*/eval-*; do
    [ -f $e/eval.json ] || continue
    d=$n/${e#$r/}; mkdir -p $d && cp $e/eval.json $d/
  done
done
exit 0
