#!/bin/bash
# session 17, by priority: obstacles_eval of the last-5 ensembles first, then circuit, then unseen rooms
cd /work/s17
e5() { R=runs/navrl_obstacles_snap100-s$2; C=$R/checkpoints
  until grep -q '"stopped": "budget"' $R/summary.json 2>/dev/null && [ -f $R/eval-obstacles_eval/eval.json ]; do sleep 20; done
  ./evensw.sh $1 $R/ens5-$1 $C/latest $C/ep1500 $C/ep1400 $C/ep1300 $C/ep1200; }
for w in obstacles_eval circuit procedural_obstacles_test; do for s in 11 12 13; do e5 $w $s; done; done
R=runs/navrl_obstacles-s7; S=$R/snaps; ./evensw.sh procedural_obstacles_test $R/ens5-procedural_obstacles_test $R/checkpoints/latest $S/ep1500 $S/ep1400 $S/ep1300 $S/ep1200
