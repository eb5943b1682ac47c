#!/usr/bin/env bash
# Stop the daemons started by slurm_up.sh (via their pid files); never fails
# if they are not running. --slurm-only keeps munged and jobs' state (used by
# slurm_up.sh when the config changes).
set -uo pipefail
[ "$(id -u)" -eq 0 ] || exec sudo -E "$0" "$@"
D="${SLURM_CI_DIR:-/tmp/navrl-slurm}"
# Pid files as named by the installed slurm.conf (it may predate $D).
conf() { sed -n "s/^$1=//p" /etc/slurm/slurm.conf 2>/dev/null | tail -n 1; }
CTLD=$(conf SlurmctldPidFile); CTLD=${CTLD:-$D/slurmctld.pid}
SLD=$(conf SlurmdPidFile); SLD=${SLD:-$D/slurmd.pid}

# stop <name> <pidfile>: only if the pid is still that program (no stale-pid
# kills), SIGTERM, wait up to 10 s, then SIGKILL.
stop() {
  local pid; pid=$(cat "$2" 2>/dev/null) || return 0
  if [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$1" ]; then
    kill "$pid" 2>/dev/null
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
    kill -0 "$pid" 2>/dev/null && { echo "slurm_down: $1 ($pid) ignored SIGTERM, killing"; kill -9 "$pid"; }
    echo "slurm_down: stopped $1 ($pid)"
  fi
  rm -f "$2"
}
if [ "${1:-}" != --slurm-only ] && [ -f "$CTLD" ]; then
  # Cancel jobs first so that no slurmstepd/job outlives slurmd.
  timeout 10 scancel --partition=debug 2>/dev/null
  for _ in $(seq 10); do [ -z "$(timeout 5 squeue -h 2>/dev/null)" ] && break; sleep 1; done
fi
stop slurmd "$SLD"
stop slurmctld "$CTLD"
if [ "${1:-}" != --slurm-only ] && [ -f "$D/munged.ours" ]; then
  stop munged /run/munge/munged.pid; rm -f "$D/munged.ours"
fi
exit 0
