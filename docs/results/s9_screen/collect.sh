#!/bin/bash
# Copies a screen run's raw outputs (no checkpoints, no trajectories) into this folder.
# Usage: collect.sh RUN_DIR...
for r in "$@"; do
  n=$(basename $r); mkdir -p $n
  cp $r/config.toml $r/episodes.csv $r/summary.json $n/ 2>/dev/null
  [ -f $r/diagnostics.csv ] && cp $r/diagnostics.csv $n/
  for e in $r/eval-*; do [ -f $e/eval.json ] && mkdir -p $n/$(basename $e) && cp $e/eval.json $n/$(basename $e)/; done
done
