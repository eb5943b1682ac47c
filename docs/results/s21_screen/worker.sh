#!/bin/bash
# Takes "ARM SEED" jobs from jobs.txt in order (a job is claimed by mkdir of its lock), trains
# ARM.toml from the screen folder at nice 19, then evaluates the run (eval_s8.sh).
cd $WORK
while true; do
  job=""
  while read -r arm seed; do
    [ -z "$arm" ] && continue
    if mkdir locks/$arm-s$seed 2>/dev/null; then job="$arm $seed"; break; fi
  done < jobs.txt
  [ -z "$job" ] && { sleep 30; [ -f stop ] && exit 0; continue; }
  set -- $job; arm=$1; seed=$2; R=runs/$arm-s$seed
  echo "$(date +%T) start $arm $seed"
  nice -n 19 $NAVRL train --config $CFGDIR/$arm.toml --seed $seed --out $R > $R.train.log 2>&1
  echo "$(date +%T) trained $arm $seed rc=$?"
  NAVRL=$NAVRL nice -n 19 $EVAL_SCRIPT $R
  echo "$(date +%T) evaluated $arm $seed"
done
