#!/bin/bash
# Trains CONFIG for SEED in sessions of EVERY episodes, keeping a lean copy of each session's
# checkpoint (without the replay buffer) as snaps/epN: the policy every EVERY episodes.
# Usage: chunked.sh ARM SEED EVERY   (ARM.toml in $WORK)
set -u
ARM=$1; SEED=$2; EVERY=$3
cd "${WORK:-/work/s16}"
B=${NAVRL:-/work/s16/navrl}
R=runs/$ARM-s$SEED
if [ ! -d $R/checkpoints/latest ]; then
  nice -n 19 $B train --config $ARM.toml --seed $SEED --out $R --session-episodes $EVERY --quiet > logs_$ARM-s$SEED.txt 2>&1 || exit 1
fi
while true; do
  n=$(python3 -c "import json; print(json.load(open('$R/checkpoints/latest/loop.json'))['episodes'])" 2>/dev/null || echo x)
  s=$R/snaps/ep$n
  if [ ! -d $s ]; then
    mkdir -p $s/checkpoints/latest/agent && cp $R/config.toml $s/ && cp $R/checkpoints/latest/{config.toml,loop.json,manifest.json} $s/checkpoints/latest/ && cp -r $R/checkpoints/latest/agent/{agent_state.json,learner} $s/checkpoints/latest/agent/
  fi
  grep -q "\"stopped\": \"budget\"" $R/summary.json 2>/dev/null && break
  nice -n 19 $B train --resume $R --session-episodes $EVERY --quiet >> logs_$ARM-s$SEED.txt 2>&1 || exit 1
done
echo "$(date +%T) chunked done $ARM $SEED" >> worker.log
