#!/usr/bin/env bash
# A single-node Slurm cluster (munged, slurmctld, slurmd; one node, partition `debug`) kept
# entirely in one folder: its own slurm.conf, munge socket, state, spool, logs and pid files.
# Nothing is written outside the folder but the munge key, and only when none exists.
#
#   scripts/slurm-local.sh start [DIR]   # prints `export SLURM_CONF=DIR/slurm.conf`
#   scripts/slurm-local.sh stop  [DIR]   # cancels its jobs, ends the daemons it started
#   scripts/slurm-local.sh status [DIR]  # exit 0 when all three daemons run
#
#   eval "$(scripts/slurm-local.sh start)"
#   recon-run -m ablation=full,no_collision hydra/launcher=slurm hydra.launcher.partition=debug
#
# DIR defaults to $SLURM_LOCAL_DIR, else ${TMPDIR:-/tmp}/recon-slurm. `start` is idempotent (a
# running cluster is left as it is); `stop` ends exactly the processes named in DIR's pid files.
# SLURM_LOCAL_CPUS (default 2) sets the node's CPUs. Needs root, munge and slurm-wlm (Debian:
# apt-get install slurm-wlm munge).
set -euo pipefail

KEY=/etc/munge/munge.key
DAEMONS=(munged slurmctld slurmd)

usage() { echo "usage: $0 start|stop|status [DIR]" >&2; exit 2; }
say() { echo "slurm-local: $*" >&2; }
die() { say "$*"; exit 1; }

[ $# -ge 1 ] || usage
CMD=$1
DIR=${2:-${SLURM_LOCAL_DIR:-${TMPDIR:-/tmp}/recon-slurm}}
CONF="$DIR/slurm.conf"

pid_of() { cat "$DIR/run/$1.pid" 2>/dev/null || true; }
alive() { local pid; pid=$(pid_of "$1"); [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; }
all_alive() { local d; for d in "${DAEMONS[@]}"; do alive "$d" || return 1; done; }

free_ports() {  # two distinct free TCP ports: slurmctld's and slurmd's
  python3 -c '
import socket
socks = [socket.socket() for _ in range(2)]
for s in socks:
    s.bind(("127.0.0.1", 0))
print(*(s.getsockname()[1] for s in socks))'
}

need_tools() {
  local tool
  [ "$(id -u)" = 0 ] || die "needs root (the daemons run as root), running as uid $(id -u)"
  for tool in munged slurmctld slurmd sinfo scancel squeue python3; do
    command -v "$tool" >/dev/null || die "'$tool' not found; install: apt-get install slurm-wlm munge"
  done
}

write_conf() {
  local ctld_port=$1 slurmd_port=$2 cpus=${SLURM_LOCAL_CPUS:-2} mem
  mem=$(awk '/^MemTotal:/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
  cat >"$CONF" <<EOF
# Written by scripts/slurm-local.sh: a single-node cluster living in $DIR.
ClusterName=recon-local
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$DIR/run/munge.socket
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/run/slurmctld.pid
SlurmdPidFile=$DIR/run/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
PlugStackConfig=$DIR/plugstack.conf
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
MpiDefault=none
ReturnToService=2
KillWait=1
MinJobAge=600
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
  : >"$DIR/plugstack.conf"
}

conf_value() { sed -n "s/^$1=//p" "$CONF" 2>/dev/null; }

start_munged() {
  if [ ! -e "$KEY" ]; then
    say "no munge key at $KEY: making one"
    install -d -m 0700 "$(dirname "$KEY")"
    (umask 077; dd if=/dev/urandom of="$KEY" bs=1024 count=1 status=none)
  fi
  munged --force --socket="$DIR/run/munge.socket" --key-file="$KEY" \
    --pid-file="$DIR/run/munged.pid" --log-file="$DIR/log/munged.log" \
    --seed-file="$DIR/state/munged.seed"
}

wait_idle() {
  local i state
  for i in $(seq 1 60); do
    state=$(SLURM_CONF="$CONF" sinfo -h -n localhost -o %t 2>/dev/null || true)
    case "$state" in
      idle*|mix*|alloc*) return 0 ;;
      drain*|down*) SLURM_CONF="$CONF" scontrol update nodename=localhost state=resume \
                      >/dev/null 2>&1 || true ;;
    esac
    sleep 0.5
  done
  die "the node did not come up in 30 s (state '${state:-none}'); logs in $DIR/log"
}

start() {
  need_tools
  if all_alive; then
    say "already running in $DIR"
    echo "export SLURM_CONF=$CONF"
    return
  fi
  stop_daemons  # whatever is left of an earlier, partial start
  mkdir -p "$DIR"
  chmod 0700 "$DIR"
  mkdir -p "$DIR/run" "$DIR/state" "$DIR/spool" "$DIR/log"
  # shellcheck disable=SC2046  # two words on purpose
  if [ ! -s "$CONF" ]; then write_conf $(free_ports); fi
  start_munged || die "munged did not start; see $DIR/log/munged.log"
  SLURM_CONF="$CONF" slurmctld -f "$CONF" || die "slurmctld did not start; see $DIR/log"
  SLURM_CONF="$CONF" slurmd -f "$CONF" -N localhost || die "slurmd did not start; see $DIR/log"
  wait_idle
  say "running in $DIR (slurmctld on port $(conf_value SlurmctldPort))"
  echo "export SLURM_CONF=$CONF"
}

stop_daemons() {
  local d pid i pids=()
  for d in "${DAEMONS[@]}"; do
    pid=$(pid_of "$d")
    if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then kill "$pid" && pids+=("$pid"); fi
  done
  for pid in "${pids[@]}"; do  # ten seconds to shut down, then SIGKILL
    for i in $(seq 1 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "$pid" 2>/dev/null; then kill -9 "$pid"; fi
  done
  for d in "${DAEMONS[@]}"; do rm -f "$DIR/run/$d.pid"; done
}

stop() {
  local i
  if alive slurmctld; then  # no job outlives the cluster
    SLURM_CONF="$CONF" scancel --full --quiet --partition=debug 2>/dev/null || true
    for i in $(seq 1 60); do
      [ -z "$(SLURM_CONF="$CONF" squeue -h -o %i 2>/dev/null)" ] && break
      sleep 0.5
    done
  fi
  stop_daemons
  say "stopped ($DIR)"
}

case "$CMD" in
  start) start ;;
  stop) stop ;;
  status) all_alive ;;
  *) usage ;;
esac
