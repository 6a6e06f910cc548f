#!/usr/bin/env bash
# A one-node SLURM cluster on this machine, for the submitit_slurm launcher (`qann sweep -m ...
# hydra/launcher=submitit_slurm hydra.launcher.partition=cpu`): Debian's slurmctld, slurmd and munge.
#   scripts/slurm-local.sh start   install the packages when missing (apt, needs root), write the config,
#                                  start munged, slurmctld and slurmd, wait until the node is idle
#   scripts/slurm-local.sh stop    stop the daemons this script started
#   scripts/slurm-local.sh status  sinfo
# Accounting is off (no slurmdbd): submitit then warns "Bypassing sacct error" while it polls; the
# jobs run all the same (qann sweep silences those warnings, see the README's cluster section).
set -euo pipefail
STATE=/tmp/qann-slurm
CONF=/etc/slurm/slurm.conf
cmd=${1:-start}

start() {
  if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null \
      || ! command -v sinfo >/dev/null; then
    echo "installing slurmctld slurmd slurm-client munge (apt)"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurmctld slurmd slurm-client munge >/dev/null \
      || { apt-get update -q >/dev/null && \
           DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurmctld slurmd slurm-client munge >/dev/null; }
  fi
  mkdir -p "$STATE" /etc/slurm /var/spool/slurmctld /var/spool/slurmd /run/munge /var/log/slurm
  host=$(hostname -s)
  cpus=$(nproc)
  mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))
  cat > "$CONF" <<CONFEOF
# written by scripts/slurm-local.sh: one node (this host), one partition
ClusterName=qann-local
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SchedulerType=sched/backfill
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ReturnToService=2
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=cpu Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONFEOF
  if [ ! -s /etc/munge/munge.key ]; then
    mkdir -p /etc/munge
    dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
    chmod 400 /etc/munge/munge.key
  fi
  chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge 2>/dev/null || true
  if ! pgrep -x munged >/dev/null; then
    runuser -u munge -- /usr/sbin/munged --force
    echo munged > "$STATE/started"
  fi
  pgrep -x slurmctld >/dev/null || { /usr/sbin/slurmctld; echo slurmctld >> "$STATE/started"; }
  pgrep -x slurmd >/dev/null || { /usr/sbin/slurmd; echo slurmd >> "$STATE/started"; }
  for _ in $(seq 1 60); do
    if sinfo -h -o "%t" 2>/dev/null | grep -qx "idle"; then
      echo "SLURM up: $(sinfo -h -o '%P %D %t %c CPUs')"
      return 0
    fi
    scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true
    sleep 1
  done
  echo "error: the node did not become idle in 60 s; see /var/log/slurm/" >&2
  sinfo >&2 || true
  return 1
}

stop() {
  [ -f "$STATE/started" ] || { echo "nothing started by this script"; return 0; }
  for d in slurmd slurmctld munged; do
    if grep -qx "$d" "$STATE/started"; then pkill -x "$d" || true; fi
  done
  rm -f "$STATE/started"
  echo "SLURM stopped"
}

case "$cmd" in
  start) start ;;
  stop) stop ;;
  status) sinfo ;;
  *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac
