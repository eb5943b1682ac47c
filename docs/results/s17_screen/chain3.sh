#!/bin/bash
# session 17, after chain2.sh's obstacles_eval for seeds 11, 12 (seed 13 paused): circuit, then unseen rooms
cd /work/s17
for w in circuit procedural_obstacles_test; do for s in 11 12; do R=runs/navrl_obstacles_snap100-s$s; C=$R/checkpoints
  ./evensw.sh $w $R/ens5-$w $C/latest $C/ep1500 $C/ep1400 $C/ep1300 $C/ep1200; done; done
