#!/bin/bash
# session 17: circuit of each single snapshot of seed 7's and 9's ensembles (s7's ensemble: 92.75 % against 4.5 % for its final checkpoint)
cd /work/s17
for C in runs/navrl_obstacles-s7/snaps/ep{1500,1400,1300,1200} runs/navrl_obstacles_snap100-s9/checkpoints/ep{1500,1400,1300,1200}; do
  O=$C/eval-circuit-single
  [ -f $O/eval.json ] || nice -n 19 ./navrl eval --world circuit --checkpoint $C --out $O > $O.log 2>&1
  python3 -c "import json; print('$C', json.load(open('$O/eval.json'))['collision_pct'])"
done
