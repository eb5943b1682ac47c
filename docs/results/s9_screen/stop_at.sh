#!/bin/bash
# Session 9: ends the training of arm $1 at wall-clock time $2 (HH:MM) with one SIGINT, as a
# first Ctrl-C does (finish the episode, checkpoint, exit); its run_arm.sh then evaluates it.
until [ "$(date +%H%M)" -ge "${2/:/}" ]; do sleep 20; done
pkill -INT -f -- "train --config $1.toml" && echo "$(date +%T) stopped $1" >> worker.log
