#!/usr/bin/env bash
# Bring up a real one-node SLURM cluster on localhost (Debian 12, no systemd
# needed). Idempotent: a second run keeps running daemons unless the config
# changed. Logs, pid files and state live in $SLURM_CI_DIR.
set -euo pipefail
[ "$(id -u)" -eq 0 ] || exec sudo -E "$0" "$@"   # daemons run as root
D="${SLURM_CI_DIR:-/tmp/navrl-slurm}"
CONF=/etc/slurm/slurm.conf                       # clients' default path: nothing to export
H="$(hostname -s 2>/dev/null || echo localhost)"
mkdir -p "$D/log" "$D/state" "$D/spool" /etc/slurm

die() {
  echo "slurm_up: ERROR: $*" >&2
  for f in "$D"/log/*.log /var/log/munge/munged.log; do
    [ -f "$f" ] && { echo "--- tail $f" >&2; tail -n 25 "$f" >&2; }
  done
  exit 1
}
# alive <pidfile> <name>: the pid file names a running <name> (not a reused pid)
alive() { local p; p=$(cat "$1" 2>/dev/null) && [ "$(cat "/proc/$p/comm" 2>/dev/null)" = "$2" ]; }
el() { awk -v a="$1" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }'; }  # seconds since $1
t0=$EPOCHREALTIME

# 1. Packages. --no-install-recommends: 9 packages instead of ~43 (-dev, hdf5,
# rrd, ... plugins are never used here).
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
   || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null \
    || die "apt-get install slurm-wlm munge failed"
  echo "slurm_up: installed slurm-wlm + munge in $(el "$t0") s"
fi
t1=$EPOCHREALTIME

# 2. munge: key + daemon (as the munge user, which owns the key and socket).
if [ ! -s /etc/munge/munge.key ]; then
  mkdir -p /etc/munge
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge:munge /etc/munge/munge.key; chmod 0400 /etc/munge/munge.key
mkdir -p /run/munge /var/lib/munge /var/log/munge
chown munge:munge /run/munge /var/lib/munge /var/log/munge; chmod 0755 /run/munge
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  runuser -u munge -- munged || die "munged failed to start"
  touch "$D/munged.ours"   # slurm_down.sh stops munged only if we started it
  for _ in $(seq 20); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.5; done
  munge -n | unmunge >/dev/null || die "munge credential round-trip fails"
fi

# 3. slurm.conf. Real CPU count; RealMemory 5% below MemTotal (a node that
# reports less than configured is drained). DefMemPerCPU so that jobs without
# --mem do not each claim the whole node's memory and run one at a time.
cpus=$(nproc)
# Socket/core/thread layout from slurmd -C when it agrees with nproc (else
# slurmd logs a topology mismatch); plain CPUs= otherwise (cpuset-limited).
hw=$(slurmd -C 2>/dev/null | head -n 1 || true)
topo=$(grep -o 'Boards=.*ThreadsPerCore=[0-9]*' <<<"$hw" || true)
[[ "$hw" == *" CPUs=$cpus "* && -n "$topo" ]] || topo=""
mem=$(( $(awk '/^MemTotal:/ {print $2}' /proc/meminfo) / 1024 * 95 / 100 ))
cat > "$D/slurm.conf.new" <<EOF
ClusterName=navrl-ci
SlurmctldHost=$H(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
# No systemd/cgroups in containers: track processes via /proc, no task binding.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
StateSaveLocation=$D/state
SlurmdSpoolDir=$D/spool
SlurmctldPidFile=$D/slurmctld.pid
SlurmdPidFile=$D/slurmd.pid
SlurmctldLogFile=$D/log/slurmctld.log
SlurmdLogFile=$D/log/slurmd.log
SchedulerType=sched/backfill
# Backfill every 1 s (default 30) so pending array tasks start as soon as a
# CPU frees; main loop every 5 s (default 60) for newly eligible jobs.
SchedulerParameters=bf_interval=1,sched_interval=5
# A requeued job waits cred_expire s (default 120) before it may run again.
AuthInfo=cred_expire=30
DefMemPerCPU=$(( mem / cpus ))
NodeName=$H NodeAddr=127.0.0.1 CPUs=$cpus $topo RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$H Default=YES MaxTime=INFINITE State=UP
EOF
if cmp -s "$D/slurm.conf.new" "$CONF"; then
  rm -f "$D/slurm.conf.new"
else # new config: stop daemons running under the old one (its pid files)
  "$(dirname "$0")/slurm_down.sh" --slurm-only
  mv "$D/slurm.conf.new" "$CONF"
fi

# 4. Daemons (they daemonize themselves and write the pid files above;
# -N: slurmd is node $H even if gethostname() differs).
alive "$D/slurmctld.pid" slurmctld || slurmctld || die "slurmctld failed to start"
alive "$D/slurmd.pid" slurmd || slurmd -N "$H" || die "slurmd failed to start"

# 5. Wait (bounded) for the node to be schedulable; fail fast if a daemon died.
start=$SECONDS
while [ $((SECONDS - start)) -lt 60 ]; do
  st=$(timeout 5 sinfo -h -n "$H" -o %T 2>/dev/null || true)
  case "$st" in
    idle*|mixed*|allocated*) break ;;
    *drain*|*fail*) scontrol show node "$H" >&2 || true; die "node $H is $st" ;;
  esac
  if [ $((SECONDS - start)) -ge 3 ]; then
    alive "$D/slurmctld.pid" slurmctld || die "slurmctld exited"
    alive "$D/slurmd.pid" slurmd || die "slurmd exited"
  fi
  sleep 1
done
case "$st" in idle*|mixed*|allocated*) ;; *) die "node $H not idle after 60 s (state: '${st:-none}')" ;; esac
echo "slurm_up: node $H up ($cpus CPUs, ${mem} MB) in $(el "$t1") s; config $CONF, logs $D/log"
sinfo
