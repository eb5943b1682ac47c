#!/bin/bash
# Session-7 to 9 screens: trains ARM.toml for each SEED, then evaluates each run under the session-5
# protocol (EVAL_SCRIPT, default ./eval_s8.sh). WORK holds ARM.toml and runs/, NAVRL is the binary;
# session 9: an arm whose ARM.bin names another binary (one with range sectors) uses that one.
# Usage: run_arm.sh ARM SEED...
set -u
ARM=$1; shift
cd "${WORK:-.}"
[ -f $ARM.bin ] && export NAVRL=$(cat $ARM.bin) NAVRL_EVAL=$(cat $ARM.bin)
for seed in "$@"; do
  out=runs/$ARM-s$seed
  [ -f $out/summary.json ] || nice -n 19 ${NAVRL:-navrl} train --config $ARM.toml --seed $seed --out $out --quiet > logs_$ARM-s$seed.txt 2>&1
  REPO=. nice -n 19 ${EVAL_SCRIPT:-./eval_s8.sh} $out
done
