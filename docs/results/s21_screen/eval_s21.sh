#!/bin/bash
# Session 21: eval_s8.sh's evaluation of the final checkpoint, then `navrl select` on the task's
# validation world (obstacles_val, or procedural_navigation_val for a goal run) over every snapshot,
# and the chosen checkpoint on the task's test worlds (skipped when it is the final checkpoint).
R=$1; B=${NAVRL:-navrl}
NAVRL=$B docs/results/s9_screen/eval_s8.sh $R
if grep -q 'reward = "negative"\|reward = "positive"' $R/config.toml; then
  V=procedural_navigation_val; TW="navigation_same navigation_eval procedural_navigation_test_strict"
else
  V=obstacles_val; TW="obstacles_eval circuit procedural_obstacles_test"
fi
# (session 21: an [agent] ensemble run skips the selection, for want of compute this session)
grep -q '^ensemble = ' $R/config.toml || $B select --run $R --world $V --envs 1 > $R/select.log 2>&1
c=$(sed -n 's/^chosen: \([^ ]*\) .*/\1/p' $R/select.log)
case $c in */checkpoints/ep*)
  for w in $TW; do
    [ -f $c/eval-$w/eval.json ] || $B eval --world $w --checkpoint $c > $c/eval-$w.log 2>&1
  done;;
esac
# an [agent] ensemble run: its networks voting too
if grep -q '^ensemble = ' $R/config.toml; then
  [ -f $R/eval-obstacles_eval-vote/eval.json ] || $B eval --world obstacles_eval --checkpoint $R --ensemble-rule vote > $R/eval-obstacles_eval-vote.log 2>&1
fi
exit 0
