#!/bin/bash
# Pops "ARM SEED" lines from jobs.txt (under a lock) and runs each: train, then the protocol's evals.
cd "${WORK:-.}"
while true; do
  job=$(flock jobs.lock bash -c 'j=$(head -n1 jobs.txt); [ -n "$j" ] && sed -i 1d jobs.txt; echo "$j"')
  [ -z "$job" ] && break
  set -- $job
  WORK=${WORK:-.} NAVRL=${NAVRL:-navrl} EVAL_SCRIPT=${EVAL_SCRIPT:-./eval_s8.sh} ./run_arm.sh $1 $2
  echo "$(date +%T) done $job" >> worker.log
done
