#!/usr/bin/env bash
# A throw-away single-node Slurm cluster on this machine, for tests and for trying the farm
# scripts (scripts/farm/slurm) without a real cluster. Everything lives under DIR: a generated
# slurm.conf, a fresh munge key, munged with its own socket, slurmctld and slurmd listening on free
# ports of 127.0.0.1, their state, spool, logs and pid files. No cgroups (proctrack/pgid,
# task/none). A system Slurm or munge, if one runs, is left alone: clients find this cluster only
# through SLURM_CONF (`env DIR` prints it), and the daemons use their own ports and socket.
#
# Usage:
#   scripts/slurm/local-cluster.sh start DIR   # DIR: a new or empty directory (short path: the
#                                              # munge socket path must fit in 107 bytes)
#   eval "$(scripts/slurm/local-cluster.sh env DIR)"   # export SLURM_CONF for sbatch, squeue, ...
#   scripts/slurm/local-cluster.sh stop DIR    # kills the daemons start recorded, by PID
#
# Exit status of start: 0 when the node is idle and a job can be submitted; 77 (ctest's
# SKIP_RETURN_CODE) with one line "local-cluster: cannot start Slurm here: REASON" when this machine
# cannot run it (Slurm or munge not installed, munged refuses to run, no loopback port); 1 with the
# daemon's log tail when a daemon that could start failed anyway (a harness or configuration bug).
# start stops what it started before it exits non-zero.
#
# Root: SlurmUser and SlurmdUser are root, jobs run as the submitting user. As a normal user
# everything runs as that user (SlurmUser=SlurmdUser=you), and jobs can only be that user's.
# Environment: LOCAL_CLUSTER_CPUS (CPUs the node advertises, default 4, may exceed the real count),
# LOCAL_CLUSTER_TIMEOUT (seconds to wait for the node to be idle, default 60).
set -euo pipefail

SKIP=77
CPUS=${LOCAL_CLUSTER_CPUS:-4}
TIMEOUT=${LOCAL_CLUSTER_TIMEOUT:-60}
NODE=vdbnode
PARTITION=local

usage() {
  echo "usage: $0 start DIR | stop DIR | env DIR" >&2
  exit 2
}
[ $# -eq 2 ] || usage
CMD=$1
DIR=$2

skip() {  # skip REASON: this machine cannot run the cluster
  echo "local-cluster: cannot start Slurm here: $*" >&2
  stop_daemons
  exit "$SKIP"
}
fail() {  # fail REASON [LOG]: a daemon that should have started did not
  echo "local-cluster: $1" >&2
  if [ $# -ge 2 ] && [ -f "$2" ]; then
    echo "--- last lines of $2:" >&2
    tail -n 20 "$2" >&2
  fi
  stop_daemons
  exit 1
}

# The PIDs start recorded, killed only if /proc says the process is still the one started here
# (its command line names DIR), so a stale pid file never kills an unrelated process.
ours() {  # ours PID: is PID alive and one of our daemons?
  [ -r "/proc/$1/cmdline" ] && tr '\0' ' ' <"/proc/$1/cmdline" | grep -qF -- "$DIR/"
}
stop_one() {  # stop_one NAME: TERM (then KILL after 5 s) the daemon in pids/NAME.pid if ours
  local pid n
  [ -f "$DIR/pids/$1.pid" ] || return 0
  pid=$(cat "$DIR/pids/$1.pid")
  if [[ "$pid" =~ ^[0-9]+$ ]] && ours "$pid"; then
    kill -TERM "$pid" 2>/dev/null || true
    for n in $(seq 50); do ours "$pid" || break; sleep 0.1; done
    if ours "$pid"; then kill -KILL "$pid" 2>/dev/null || true; fi
  fi
  rm -f "$DIR/pids/$1.pid"
}
stop_daemons() {
  local n jobs
  [ -d "$DIR/pids" ] || return 0
  # Jobs first, while slurmctld and slurmd still run: slurmstepd outlives slurmd by design.
  if [ -f "$DIR/pids/slurmctld.pid" ] && ours "$(cat "$DIR/pids/slurmctld.pid")"; then
    jobs=$(SLURM_CONF="$DIR/etc/slurm.conf" squeue -h -t PD,R,CG,S -o %A 2>/dev/null | sort -u || true)
    if [ -n "$jobs" ]; then
      # shellcheck disable=SC2086
      SLURM_CONF="$DIR/etc/slurm.conf" scancel $jobs 2>/dev/null || true
      for n in $(seq 100); do
        [ -z "$(SLURM_CONF="$DIR/etc/slurm.conf" squeue -h -t R,CG -o %A 2>/dev/null)" ] && break
        sleep 0.1
      done
    fi
  fi
  stop_one slurmd
  stop_one slurmctld
  stop_one munged
}

free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

start() {
  local bin
  for bin in munged munge unmunge slurmctld slurmd sbatch squeue scontrol sinfo python3; do
    command -v "$bin" >/dev/null 2>&1 || PATH="$PATH:/usr/sbin:/sbin" command -v "$bin" >/dev/null 2>&1 ||
      skip "'$bin' not found (install slurmctld slurmd slurm-client munge: scripts/install-deps.sh)"
  done
  export PATH="$PATH:/usr/sbin:/sbin"
  if [ -e "$DIR" ] && [ -n "$(ls -A "$DIR" 2>/dev/null)" ]; then
    echo "local-cluster: $DIR is not empty (stop a previous cluster and remove it first)" >&2
    exit 2
  fi
  mkdir -p "$DIR"
  DIR=$(cd "$DIR" && pwd -P)
  local sock="$DIR/munge/munge.socket"
  if [ ${#sock} -gt 100 ]; then
    echo "local-cluster: $DIR is too long a path for the munge socket (${#sock} > 100 bytes); use a short one, e.g. under /tmp" >&2
    exit 2
  fi
  chmod 0700 "$DIR"
  mkdir -p "$DIR"/{etc,munge,state,spool/$NODE,log,pids}
  chmod 0700 "$DIR/munge"

  local user uid
  user=$(id -un)
  uid=$(id -u)

  # munge: a fresh key (1024 random bytes, like mungekey --create), own socket, pid, log, seed.
  ( umask 077; head -c 1024 /dev/urandom >"$DIR/munge/munge.key" )
  # -F: in the foreground, so $! is the daemon itself; setsid so it outlives this script.
  # --force: munged otherwise refuses a socket directory whose parent (e.g. /tmp) others can
  # write to; the directory itself is 0700 and ours.
  setsid munged -F --force --socket="$sock" --key-file="$DIR/munge/munge.key" \
    --pid-file="$DIR/munge/munged.pid" --log-file="$DIR/log/munged.log" \
    --seed-file="$DIR/munge/munged.seed" --num-threads=2 \
    </dev/null >>"$DIR/log/munged.out" 2>&1 &
  echo $! >"$DIR/pids/munged.pid"
  local n
  for n in $(seq 100); do [ -S "$sock" ] && break; ours "$(cat "$DIR/pids/munged.pid")" || break; sleep 0.1; done
  if [ ! -S "$sock" ]; then
    local why
    why=$(cat "$DIR/log/munged.out" "$DIR/log/munged.log" 2>/dev/null | grep -v '^$' | tail -n 1)
    skip "munged did not start: ${why:-no socket at $sock}"
  fi
  if ! munge -n -S "$sock" 2>/dev/null | unmunge -S "$sock" >/dev/null 2>&1; then
    fail "munged runs but a credential does not round-trip (munge -n | unmunge)" "$DIR/log/munged.log"
  fi

  local ctld_port slurmd_port host attempt state=""
  host=$(hostname -s)
  # A free port can be taken by another process before a daemon binds it: then try new ports.
  # (A foreign listener on the port would hold scontrol ping for 2 x MessageTimeout: timeout 5.)
  port_taken() {  # port_taken DAEMON: could DAEMON not bind its port? Then stop it and slurmctld.
    grep -qs 'Address already in use' "$DIR/log/$1.log" "$DIR/log/$1.out" || return 1
    [ "$attempt" -lt 3 ] || return 1
    echo "local-cluster: $1's port was taken, trying other ports" >&2
    stop_one slurmd
    stop_one slurmctld
    return 0
  }
  for attempt in 1 2 3; do
    rm -f "$DIR"/log/slurm*
    ctld_port=$(free_port) || skip "cannot bind a port on 127.0.0.1"
    slurmd_port=$(free_port) || skip "cannot bind a port on 127.0.0.1"
    while [ "$slurmd_port" = "$ctld_port" ]; do slurmd_port=$(free_port); done

    cat >"$DIR/etc/slurm.conf" <<EOF
# Generated by scripts/slurm/local-cluster.sh for a single-node test cluster in $DIR.
ClusterName=vdbbake
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
AuthInfo=socket=$sock
CredType=cred/munge
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool/%n
SlurmctldPidFile=$DIR/state/slurmctld.pid
SlurmdPidFile=$DIR/spool/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# No cgroups: jobs are tracked by process group, tasks are not bound.
ProctrackType=proctrack/pgid
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
JobContainerType=job_container/none
MpiDefault=none
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
# Start a job as soon as it is eligible: ~1 s from submit (or a dependency met) to start instead of
# ~3 s with the defaults.
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0
# The node may advertise more CPUs than the machine has (CPUs=$CPUS).
SlurmdParameters=config_overrides
ReturnToService=2
# Keep finished jobs visible to scontrol for 10 min (tests read their final state).
MinJobAge=600
MailProg=/bin/true
SlurmdTimeout=60
SlurmctldTimeout=60
MessageTimeout=20
InactiveLimit=0
KillWait=5
NodeName=$NODE NodeAddr=127.0.0.1 NodeHostname=$host CPUs=$CPUS State=UNKNOWN
PartitionName=$PARTITION Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
    export SLURM_CONF="$DIR/etc/slurm.conf"

    # -D: foreground (so $! is the daemon), -i: ignore saved state, -c: clear the job queue.
    setsid slurmctld -D -i -c -f "$SLURM_CONF" </dev/null >>"$DIR/log/slurmctld.out" 2>&1 &
    echo $! >"$DIR/pids/slurmctld.pid"
    for n in $(seq $((TIMEOUT * 5))); do
      timeout 5 scontrol ping 2>/dev/null | grep -q 'is UP' && break
      ours "$(cat "$DIR/pids/slurmctld.pid")" || break
      grep -qs 'Address already in use' "$DIR/log/slurmctld.log" "$DIR/log/slurmctld.out" && break
      sleep 0.2
    done
    if ! timeout 5 scontrol ping 2>/dev/null | grep -q 'is UP'; then
      port_taken slurmctld && continue
      ours "$(cat "$DIR/pids/slurmctld.pid")" || fail "slurmctld exited at start" "$DIR/log/slurmctld.log"
      fail "slurmctld did not answer within ${TIMEOUT}s (scontrol ping)" "$DIR/log/slurmctld.log"
    fi

    setsid slurmd -D -N "$NODE" -f "$SLURM_CONF" </dev/null >>"$DIR/log/slurmd.out" 2>&1 &
    echo $! >"$DIR/pids/slurmd.pid"
    state=""
    for n in $(seq $((TIMEOUT * 5))); do
      state=$(sinfo -h -n "$NODE" -o '%T' 2>/dev/null || true)
      [ "$state" = "idle" ] && break
      ours "$(cat "$DIR/pids/slurmd.pid")" || break
      grep -qs 'Address already in use' "$DIR/log/slurmd.log" "$DIR/log/slurmd.out" && break
      sleep 0.2
    done
    [ "$state" = "idle" ] && break
    port_taken slurmd && continue
    ours "$(cat "$DIR/pids/slurmd.pid")" || fail "slurmd exited at start" "$DIR/log/slurmd.log"
    fail "node $NODE is '${state:-unknown}', not idle, after ${TIMEOUT}s" "$DIR/log/slurmd.log"
  done
  echo "local-cluster: up in $DIR (node $NODE, $CPUS CPUs, partition $PARTITION," \
    "slurmctld 127.0.0.1:$ctld_port, slurmd :$slurmd_port, user $user uid $uid)"
  echo "local-cluster: export SLURM_CONF=$SLURM_CONF"
}

case "$CMD" in
  start)
    start
    ;;
  stop)
    [ -d "$DIR" ] || { echo "local-cluster: no cluster directory $DIR" >&2; exit 2; }
    DIR=$(cd "$DIR" && pwd -P)
    stop_daemons
    echo "local-cluster: stopped $DIR"
    ;;
  env)
    DIR=$(cd "$DIR" && pwd -P)
    [ -f "$DIR/etc/slurm.conf" ] || { echo "local-cluster: no slurm.conf in $DIR" >&2; exit 2; }
    echo "export SLURM_CONF=$DIR/etc/slurm.conf"
    ;;
  *)
    usage
    ;;
esac
