#!/usr/bin/env bash
# A single-node Slurm cluster on this machine (munged + slurmctld + slurmd, no systemd), for
# knitfarm's tests and for trying the Slurm backend without a site cluster.
#
#   scripts/slurm-cluster.sh start    # configure and start (idempotent), wait until the node is idle
#   scripts/slurm-cluster.sh stop     # stop only the daemons this script started (by pid file)
#   scripts/slurm-cluster.sh status   # exit 0 when the cluster answers
#
# Needs root and Debian's slurm-wlm and munge (scripts/setup.sh installs them). It writes
# /etc/slurm/slurm.conf only when no other configuration is there or the one there is its own.
# The pids it starts are kept in /run/knitwear-slurm/ and checked against /proc/PID/comm before
# any signal, so it never stops a daemon it did not start.
set -euo pipefail

STATE=/run/knitwear-slurm
CONF=/etc/slurm/slurm.conf
MARK="# knitwear single-node cluster (scripts/slurm-cluster.sh)"
PARTITION=${KNIT_SLURM_PARTITION:-batch}

log() { echo "slurm-cluster: $*" >&2; }

pid_alive() {  # pid_alive PIDFILE COMM
  local f=$1 comm=$2 pid
  [[ -s $f ]] || return 1
  pid=$(<"$f")
  [[ $pid =~ ^[0-9]+$ && -r /proc/$pid/comm && $(</proc/$pid/comm) == "$comm" ]]
}

wait_for() {  # wait_for SECONDS WHAT CMD...
  local end=$((SECONDS + $1)) what=$2
  shift 2
  until "$@" >/dev/null 2>&1; do
    if ((SECONDS >= end)); then log "timed out waiting for $what"; return 1; fi
    sleep 0.2
  done
}

answers() { local o; o=$(scontrol ping 2>/dev/null) || return 1; grep -q UP <<<"$o"; }
node_idle() { local o; o=$(sinfo -h -n "$(hostname -s)" -o %T 2>/dev/null) || return 1; [[ $o == idle* || $o == mixed* || $o == alloc* ]]; }

start() {
  [[ $(id -u) == 0 ]] || { log "needs root (it starts munged, slurmctld and slurmd)"; exit 2; }
  for c in munged slurmctld slurmd sinfo scontrol; do
    command -v "$c" >/dev/null || { log "$c not found: run scripts/setup.sh (packages slurm-wlm and munge)"; exit 2; }
  done
  mkdir -p "$STATE"

  # munge: its socket directory is not created without systemd; munged runs as user munge.
  install -d -o munge -g munge -m 0700 /etc/munge /var/log/munge
  install -d -o munge -g munge -m 0711 /var/lib/munge
  install -d -o munge -g munge -m 0755 /run/munge
  [[ -s /etc/munge/munge.key ]] || mungekey --create --keyfile=/etc/munge/munge.key
  chown munge:munge /etc/munge/munge.key
  chmod 0400 /etc/munge/munge.key
  if ! pid_alive "$STATE/munged.pid" munged; then
    if pid_alive /run/munge/munged.pid munged; then
      log "using the munged that runs already (pid $(</run/munge/munged.pid))"
    else
      rm -f /run/munge/munged.pid
      runuser -u munge -- /usr/sbin/munged --pid-file=/run/munge/munged.pid
      wait_for 10 "munged" test -s /run/munge/munged.pid
      cp /run/munge/munged.pid "$STATE/munged.pid"
    fi
  fi
  wait_for 10 "a munge round trip" sh -c 'munge -n | unmunge'

  # Configuration: the node line as slurmd sees this host (more declared than present drains it).
  local host nodeline new
  host=$(hostname -s)
  getent hosts "$host" >/dev/null || echo "127.0.0.1 $host" >>/etc/hosts
  nodeline=$(slurmd -C | head -n1)
  [[ $nodeline == NodeName=* ]] || { log "slurmd -C failed: $nodeline"; exit 1; }
  if [[ -s $CONF ]] && ! grep -qF "$MARK" "$CONF"; then
    log "$CONF exists and is not this script's: leaving it, and not starting a cluster over it"
    exit 2
  fi
  install -d -m 0755 /etc/slurm
  install -d -o slurm -g slurm -m 0755 /var/lib/slurm/slurmctld /var/log/slurm /run/slurm
  install -d -m 0755 /var/lib/slurm/slurmd
  new=$(mktemp)
  cat >"$new" <<EOF
$MARK
ClusterName=knitwear
SlurmctldHost=$host
SlurmUser=slurm
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# A requeued task waits for its old credential to expire (120 s by default).
AuthInfo=cred_expire=10
MailProg=/bin/true
MpiDefault=none
SwitchType=switch/none
# No cgroups here: processes are tracked by parent pid, nothing is enforced.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
# A pass every second (defaults 60 s / 30 s), so short tasks start without waiting.
SchedulerParameters=sched_interval=1,bf_interval=1
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MaxArraySize=100001
MaxJobCount=200000
StateSaveLocation=/var/lib/slurm/slurmctld
SlurmdSpoolDir=/var/lib/slurm/slurmd
SlurmctldPidFile=/run/slurm/slurmctld.pid
SlurmdPidFile=/run/slurm/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
MinJobAge=300
KillWait=10
$nodeline State=UNKNOWN
PartitionName=$PARTITION Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  local changed=0
  cmp -s "$new" "$CONF" || { install -m 0644 "$new" "$CONF"; changed=1; }
  rm -f "$new"

  if pid_alive "$STATE/slurmctld.pid" slurmctld; then
    ((changed)) && scontrol reconfigure
  else
    rm -f /run/slurm/slurmctld.pid
    slurmctld -c   # cold start: no jobs from an earlier run
    wait_for 15 "slurmctld" test -s /run/slurm/slurmctld.pid
    cp /run/slurm/slurmctld.pid "$STATE/slurmctld.pid"
  fi
  wait_for 30 "slurmctld to answer" answers
  if ! pid_alive "$STATE/slurmd.pid" slurmd; then
    rm -f /run/slurm/slurmd.pid
    slurmd
    wait_for 15 "slurmd" test -s /run/slurm/slurmd.pid
    cp /run/slurm/slurmd.pid "$STATE/slurmd.pid"
  fi
  if ! wait_for 60 "node $host idle" node_idle; then
    scontrol update nodename="$host" state=resume 2>/dev/null || true
    wait_for 15 "node $host idle after resume" node_idle || { tail -n 20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2; exit 1; }
  fi
  log "up: node $host in partition $PARTITION"
}

stop_one() {  # stop_one NAME
  local f=$STATE/$1.pid pid
  [[ -s $f ]] || return 0
  pid=$(<"$f")
  if pid_alive "$f" "$1"; then
    kill -TERM "$pid" 2>/dev/null || true
    local end=$((SECONDS + 20))
    while [[ -d /proc/$pid ]] && ((SECONDS < end)); do sleep 0.2; done
    [[ -d /proc/$pid ]] && kill -KILL "$pid" 2>/dev/null || true
  fi
  rm -f "$f"
}

case ${1:-} in
  start) start ;;
  stop) stop_one slurmd; stop_one slurmctld; stop_one munged; log "stopped what it had started" ;;
  status) answers && node_idle ;;
  *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac
