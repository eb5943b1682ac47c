#!/bin/bash
# As run in session 5: WORK is the folder with the screen configs and runs/, REPO the repository, NAVRL the binary.
# Oracle and random on every shipped world (session 5), the ceiling and the floor.
cd "${REPO:-.}"  # the repository root
for w in obstacles_eval circuit navigation_eval navigation_same obstacles navigation; do
  for p in oracle random; do
    out=${WORK:-.}/evals/$p-$w
    [ -f $out/eval.json ] && continue
    eps=""; [ $w = navigation ] && eps="--episodes 1000"; [ $w = obstacles ] && eps="--episodes 600"
    nice -n 10 ${WORK:-.}/navrl-eval eval --world $w --policy $p --out $out $eps --envs 1 > ${WORK:-.}/evals_$p-$w.txt 2>&1
  done
done
echo done > ${WORK:-.}/oracle.done
