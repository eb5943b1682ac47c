#!/bin/bash
# Session-12 evaluation of one run: session 8's protocol (docs/results/s9_screen/eval_s8.sh), then,
# for navigation runs, the strict unseen suite at the training rooms' 0.3 m collision distance (a
# diagnostic, docs/RESULTS.md session 12). Evaluations already written are skipped.
R=$1; B=${NAVRL_EVAL:-${NAVRL:-navrl}}
"$(dirname "$0")/../s9_screen/eval_s8.sh" "$R"
W=${STRICT03:-$(dirname "$0")/procedural_navigation_test_strict03.toml}
if grep -q 'reward = "negative"\|reward = "positive"' $R/config.toml && [ ! -f $R/eval-procedural_navigation_test_strict03/eval.json ]; then
  $B eval --world $W --checkpoint $R --out $R/eval-procedural_navigation_test_strict03 > $R/eval-procedural_navigation_test_strict03.log 2>&1
fi
exit 0
