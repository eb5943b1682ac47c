#!/bin/bash
# Session-7 evaluation of one run, by the world it trained on: obstacle runs on obstacles_eval
# (600 episodes), circuit v2 (400), 100 episodes of the training starts and the unseen procedural
# suite (600); navigation runs on navigation_same and navigation_eval (1 000 each). Every
# collision is counted on the full laser ring (the protocol's), whatever the run trained with.
R=$1; B=${NAVRL_EVAL:-${NAVRL:-navrl}}
# the evaluating binary may still be building while the first runs train
while [ ! -x "$(command -v $B)" ]; do sleep 30; done
ev() { w=$1; o=$2; shift 2; [ -f $R/eval-$o/eval.json ] || $B eval --world $w --checkpoint $R --out $R/eval-$o "$@" > $R/eval-$o.log 2>&1; }
if grep -q 'reward = "negative"\|reward = "positive"' $R/config.toml; then
  ev navigation_same navigation_same; ev navigation_eval navigation_eval
else
  ev obstacles_eval obstacles_eval; ev circuit circuit; ev obstacles obstacles --episodes 100
  ev procedural_obstacles_test procedural_obstacles_test
  # a run trained on procedural rooms: the same suite on its own training layouts (the gap)
  grep -q '^world = "procedural_obstacles"' $R/config.toml && ev procedural_obstacles_test procedural_obstacles_test-training --layouts training
  # a run trained on a front arc: also its own count (eval.json's collision_arc_deg says which)
  arc=$(sed -n 's/^collision_arc_deg = \([0-9.]*\).*/\1/p' $R/config.toml)
  [ -n "$arc" ] && [ "$arc" != "360" ] && [ "$arc" != "360.0" ] && ev obstacles_eval obstacles_eval-arc$arc --collision-arc-deg $arc
fi
