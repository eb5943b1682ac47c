#!/bin/bash
# As run in session 5: WORK is the folder with the screen configs and runs/, REPO the repository, NAVRL the binary.
# Session-5 screen of hypothesis 3 (gradient clipping at 10) on the far encoding, 3 seeds.
cd ${WORK:-.}
while [ ! -f screen.done ]; do sleep 15; done
for seed in 1 2 3; do
  out=runs/far_clip-s$seed
  [ -f $out/summary.json ] && continue
  ./navrl train --config far_clip.toml --seed $seed --out $out --quiet > logs_far_clip-s$seed.txt 2>&1
  nice -n 10 ./eval_run.sh ${WORK:-.}/runs/far_clip-s$seed
done
echo done > screen2.done
