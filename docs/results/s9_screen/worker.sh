#!/bin/bash
# Pops "ARM SEED" lines from $JOBS (default jobs.txt, under a lock) and runs each: train, then the
# protocol's evals. Session 9: one queue per worker (JOBS=jobsA.txt, jobsB.txt).
# Session 13: a queue that cannot be shortened (a full disk) stops the worker instead of rerunning its head.
cd "${WORK:-.}"; JOBS=${JOBS:-jobs.txt}
while true; do
  job=$(flock $JOBS.lock bash -c 'j=$(head -n1 "$1"); [ -n "$j" ] && { sed -i 1d "$1" || exit 1; }; echo "$j"' _ "$JOBS")
  [ -z "$job" ] && break
  set -- $job
  WORK=${WORK:-.} NAVRL=${NAVRL:-navrl} EVAL_SCRIPT=${EVAL_SCRIPT:-./eval_s8.sh} ./run_arm.sh $1 $2
  echo "$(date +%T) done $job" >> worker.log
done
