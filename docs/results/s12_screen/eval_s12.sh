#!/bin/bash
# Session-8 evaluation of one run (session 12: plus the strict unseen suite at 0.3 m for navigation runs), by the world it trained on: obstacle runs on obstacles_eval
# (600 episodes), circuit v2 (400), 100 episodes of the training starts and the unseen procedural
# suite (600); navigation runs on navigation_same and navigation_eval (1 000 each) and the unseen
# procedural navigation suite (500). A run trained on procedural rooms is also evaluated on its
# own first training layouts under the suite's rules (--layouts training: the generalisation
# gap). Every collision is counted on the full laser ring (the protocol's), whatever the run
# trained with. Evaluations already written are skipped.
R=$1; B=${NAVRL_EVAL:-${NAVRL:-navrl}}
ev() { w=$1; o=$2; shift 2; [ -f $R/eval-$o/eval.json ] || $B eval --world $w --checkpoint $R --out $R/eval-$o "$@" > $R/eval-$o.log 2>&1; }
if grep -q 'reward = "negative"\|reward = "positive"' $R/config.toml; then
  ev navigation_same navigation_same; ev navigation_eval navigation_eval
  ev procedural_navigation_test procedural_navigation_test
  # the same unseen layouts with collisions ending the episode (issue 14's navigation target)
  ev procedural_navigation_test_strict procedural_navigation_test_strict
  # session 12: the same suite at the training rooms' 0.3 m collision distance (a diagnostic)
  ev ${STRICT03:-docs/results/s12_screen/procedural_navigation_test_strict03.toml} procedural_navigation_test_strict03
  grep -q '^world = "procedural_navigation"' $R/config.toml && ev procedural_navigation_test procedural_navigation_test-training --layouts training
else
  ev obstacles_eval obstacles_eval; ev circuit circuit; ev obstacles obstacles --episodes 100
  ev procedural_obstacles_test procedural_obstacles_test
  grep -q '^world = "procedural_obstacles"' $R/config.toml && ev procedural_obstacles_test procedural_obstacles_test-training --layouts training
  arc=$(sed -n 's/^collision_arc_deg = \([0-9.]*\).*/\1/p' $R/config.toml)
  [ -n "$arc" ] && [ "$arc" != "360" ] && [ "$arc" != "360.0" ] && ev obstacles_eval obstacles_eval-arc$arc --collision-arc-deg $arc
fi
exit 0
