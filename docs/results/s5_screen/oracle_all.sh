#!/bin/bash
# Oracle and random on every shipped world (session 5), the ceiling and the floor.
cd /work/main
for w in obstacles_eval circuit navigation_eval navigation_same obstacles navigation; do
  for p in oracle random; do
    out=/work/s5/evals/$p-$w
    [ -f $out/eval.json ] && continue
    eps=""; [ $w = navigation ] && eps="--episodes 1000"; [ $w = obstacles ] && eps="--episodes 600"
    nice -n 10 /work/s5/navrl-eval eval --world $w --policy $p --out $out $eps --envs 1 > /work/s5/evals_$p-$w.txt 2>&1
  done
done
echo done > /work/s5/oracle.done
