#!/usr/bin/env bash
# A one-node SLURM cluster on this machine, to run the DAG through a real scheduler:
#   bash scripts/slurm-local.sh up       install slurm-wlm + munge (Debian), write slurm.conf,
#                                        start munged, slurmctld, slurmd; wait for an idle node
#   bash scripts/slurm-local.sh down     stop only the daemons this script started
#   bash scripts/slurm-local.sh status   sinfo and the daemons' pid files
# As root. State (pid files, logs, spool) in $FLYNN_SLURM_DIR (default /var/tmp/flynn-slurm).
# No accounting daemon: sacct does not work here, so Snakemake's SLURM executor must check jobs
# with squeue (--slurm-status-command squeue); MinJobAge keeps finished jobs visible to it.
set -euo pipefail
state=${FLYNN_SLURM_DIR:-/var/tmp/flynn-slurm}
conf=/etc/slurm/slurm.conf
marker="# written by flynn scripts/slurm-local.sh"
wait_s=${FLYNN_SLURM_WAIT_S:-60}

log() { printf 'slurm-local: %s\n' "$*" >&2; }

running() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

install_packages() {
  command -v slurmctld >/dev/null && command -v munged >/dev/null && return 0
  log "installing Debian's slurm-wlm and munge"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
}

start_munge() {
  if pgrep -x munged >/dev/null; then
    return 0
  fi
  if [ ! -s /etc/munge/munge.key ]; then
    log "creating /etc/munge/munge.key"
    if command -v mungekey >/dev/null; then mungekey --create --force; else
      dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    chown munge:munge /etc/munge/munge.key
    chmod 0400 /etc/munge/munge.key
  fi
  mkdir -p /run/munge
  chown munge:munge /run/munge
  runuser -u munge -- /usr/sbin/munged
  cp /run/munge/munged.pid "$state/munged.pid"
  echo started > "$state/munged.ours"
  log "munged started (pid $(cat "$state/munged.pid"))"
}

write_conf() {
  if [ -f "$conf" ] && ! grep -qF "$marker" "$conf"; then
    log "$conf exists and was not written by this script; leaving it (and this cluster) alone"
    exit 1
  fi
  local node
  # The node line as slurmd sees this machine (CPUs, sockets, cores, memory), less UpTime.
  node=$(slurmd -C | head -1 | sed 's/ UpTime=.*//')
  mkdir -p "$(dirname "$conf")" "$state/ctld" "$state/slurmd"
  cat > "$conf.tmp" <<EOF
$marker; 'slurm-local.sh down' stops its daemons
ClusterName=flynn-local
SlurmctldHost=$(hostname -s)
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
MinJobAge=3600
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/slurmd
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/slurmctld.log
SlurmdLogFile=$state/slurmd.log
$node State=UNKNOWN
PartitionName=cpu Nodes=ALL Default=YES MaxTime=INFINITE State=UP
# No GRES here: the partition exists so that the profile's GPU rules can be submitted.
PartitionName=gpu Nodes=ALL MaxTime=INFINITE State=UP
EOF
  mv "$conf.tmp" "$conf"
}

wait_idle() {
  local deadline=$((SECONDS + wait_s)) states
  while [ $SECONDS -lt $deadline ]; do
    states=$(sinfo -h -N -o '%T' 2>/dev/null || true)
    if [ -n "$states" ] && ! grep -qv '^idle' <<<"$states"; then
      log "node idle: $(sinfo -h -N -o '%N %c CPUs %m MB' | head -1)"
      return 0
    fi
    sleep 1
  done
  log "the node did not become idle within ${wait_s} s; daemon logs:"
  tail -n 20 "$state/slurmctld.log" "$state/slurmd.log" >&2 || true
  exit 1
}

up() {
  [ "$(id -u)" -eq 0 ] || { log "run as root"; exit 1; }
  mkdir -p "$state"
  install_packages
  write_conf  # first: a slurm.conf that is not ours stops everything before a daemon starts
  start_munge
  if ! running "$state/slurmctld.pid"; then
    slurmctld
    echo started > "$state/slurmctld.ours"
  fi
  if ! running "$state/slurmd.pid"; then
    slurmd
    echo started > "$state/slurmd.ours"
  fi
  wait_idle
}

stop() {
  local name=$1 pid_file="$state/$1.pid"
  # Only what this script started (a daemon that was already running is someone else's).
  [ -f "$state/$name.ours" ] && [ -f "$pid_file" ] || return 0
  if running "$pid_file"; then
    kill "$(cat "$pid_file")"
    for _ in $(seq 50); do running "$pid_file" || break; sleep 0.1; done
    if running "$pid_file"; then
      # Its pid file stays, so that a second 'down' tries again.
      log "$name (pid $(cat "$pid_file")) still running 5 s after SIGTERM"
      return 0
    fi
    log "$name stopped"
  fi
  rm -f "$pid_file" "$state/$name.ours"
}

down() {
  stop slurmd
  stop slurmctld
  stop munged
}

case "${1:-}" in
  up) up ;;
  down) down ;;
  status)
    sinfo || true
    for f in "$state"/*.pid; do
      if [ -f "$f" ]; then echo "$(basename "$f" .pid): $(cat "$f")"; fi
    done
    ;;
  *) echo "usage: $0 up|down|status" >&2; exit 2 ;;
esac
