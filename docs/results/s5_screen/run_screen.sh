#!/bin/bash
# As run in session 5: WORK is the folder with the screen configs and runs/, REPO the repository, NAVRL the binary.
# Session-5 screen of hypothesis 1 (depth encoding): quick.toml's budget, 3 seeds per arm.
cd ${WORK:-.}
for seed in 1 2 3; do
  for arm in paper_enc far_enc; do
    out=runs/$arm-s$seed
    [ -f $out/summary.json ] && continue
    nice -n 19 ./navrl train --config $arm.toml --seed $seed --out $out --quiet > logs_$arm-s$seed.txt 2>&1
  done
done
echo done > screen.done
