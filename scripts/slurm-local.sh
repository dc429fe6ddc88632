#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, localhost only: installs Debian's `slurm-wlm` and
# `munge` (apt-get; needs root or sudo), writes a minimal slurm.conf for this host (its real CPU
# count and memory), and starts munged, slurmctld and slurmd. Idempotent: a running cluster is
# left as it is. `scripts/slurm-local.sh stop` stops the daemons it started.
#
# Used by CI (.ci/run) for the Slurm integration test (crates/cli/tests/slurm_cli.rs).
set -euo pipefail

SUDO=""
[ "$(id -u)" = 0 ] || SUDO="sudo"
CONF_DIR=/etc/slurm
STATE=/var/lib/casx-slurm
RUN=/run/casx-slurm

if [ "${1:-}" = stop ]; then
  for d in slurmd slurmctld munged; do
    if [ -f "$RUN/$d.pid" ]; then $SUDO kill "$(cat "$RUN/$d.pid")" 2>/dev/null || true; fi
  done
  exit 0
fi

if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  echo "== installing slurm-wlm and munge"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq slurm-wlm munge >/dev/null
fi

if command -v sinfo >/dev/null 2>&1 && timeout 10 sinfo -h -o %T 2>/dev/null | grep -Eq '^(idle|mixed|allocated)'; then
  echo "== Slurm already running: $(sinfo -h -o '%N %c CPUs %m MB %T')"
  exit 0
fi

HOST=$(hostname -s)
CPUS=$(nproc --all)
# slurmd refuses a node whose configured memory exceeds what it sees; leave a little headroom.
MEM_MB=$(awk '/MemTotal/ {print int($2 / 1024 * 0.95)}' /proc/meminfo)

$SUDO mkdir -p "$CONF_DIR" "$STATE/ctld" "$STATE/d" "$RUN" /var/log/casx-slurm
$SUDO tee "$CONF_DIR/slurm.conf" >/dev/null <<EOF
# Written by casx scripts/slurm-local.sh: one node, this host, localhost only.
ClusterName=casx-local
SlurmctldHost=$HOST
SlurmctldAddr=127.0.0.1
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
# The tests run many jobs of a second or less (casx study --tiny --backend slurm): schedule them
# without delay. Measured on 2 CPUs, 20 array tasks of `true` end in 25 s with Slurm's defaults
# and in 10 s with these.
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0
ReturnToService=2
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/d
SlurmctldPidFile=$RUN/slurmctld.pid
SlurmdPidFile=$RUN/slurmd.pid
SlurmctldLogFile=/var/log/casx-slurm/slurmctld.log
SlurmdLogFile=/var/log/casx-slurm/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
MinJobAge=300
MaxArraySize=10001
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM_MB State=UNKNOWN
PartitionName=casx Nodes=$HOST Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
EOF

# munge: a key, then the daemon.
if [ ! -s /etc/munge/munge.key ]; then
  $SUDO mkdir -p /etc/munge
  $SUDO dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
$SUDO chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge 2>/dev/null || true
$SUDO chmod 0400 /etc/munge/munge.key
$SUDO mkdir -p /run/munge && $SUDO chown munge:munge /run/munge
if ! pgrep -x munged >/dev/null; then
  $SUDO -u munge /usr/sbin/munged --pid-file=/run/munge/munged.pid 2>/dev/null \
    || $SUDO runuser -u munge -- /usr/sbin/munged
  cp /run/munge/munged.pid "$RUN/munged.pid" 2>/dev/null || true
fi
munge -n | unmunge >/dev/null

pgrep -x slurmctld >/dev/null || $SUDO slurmctld
pgrep -x slurmd >/dev/null || $SUDO slurmd

for _ in $(seq 1 30); do
  if timeout 5 sinfo -h -o %T 2>/dev/null | grep -Eq '^(idle|mixed|allocated)'; then
    echo "== Slurm running: $(sinfo -h -o '%N %c CPUs %m MB %T')"
    exit 0
  fi
  sleep 1
done
echo "Slurm did not come up; sinfo says:" >&2
sinfo -N -l >&2 || true
tail -n 20 /var/log/casx-slurm/slurmctld.log /var/log/casx-slurm/slurmd.log >&2 || true
exit 1
