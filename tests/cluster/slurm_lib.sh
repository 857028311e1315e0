# shellcheck shell=bash
# A real single-node Slurm on localhost for tests: source this file, then
#
#   slurm_up [DIR]      start munged, slurmctld and slurmd with their own config, key, sockets,
#                       state, spool and logs under DIR (default: a new temp dir); exports
#                       SLURM_CONF (every client command needs it) and SLURM_TEST_DIR; returns
#                       when the node is idle (bounded wait)
#   slurm_down [DIR]    cancel every job, wait for the job processes to go, stop the daemons
#                       that slurm_up started, by their PIDs (never by name); with DIR, the
#                       cluster that another shell started there (PIDs in DIR/run/pids)
#
# slurm_ensure_installed apt-installs slurmctld, slurmd, slurm-client and munge if a command is
# missing (slurm_up calls it). Nothing outside DIR is written or started: the machine's own
# munge (/etc/munge) and Slurm config (/etc/slurm) are neither used nor touched.
# Logs: DIR/log/{munged,slurmctld,slurmd}.log.

SLURM_LIB_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

_slurm_log() { echo "slurm: $*" >&2; }

slurm_ensure_installed() {
  local missing=() cmd
  for cmd in slurmctld slurmd sbatch squeue scontrol sinfo scancel munged munge unmunge; do
    PATH=$PATH:/usr/sbin:/sbin command -v "$cmd" >/dev/null 2>&1 || missing+=("$cmd")
  done
  [[ ${#missing[@]} -eq 0 ]] && return 0
  _slurm_log "missing ${missing[*]}: apt-get install slurmctld slurmd slurm-client munge"
  # keep the packages' maintainer scripts from starting the system's own daemons
  local policy=/usr/sbin/policy-rc.d made_policy=0
  if [[ ! -e $policy ]]; then
    printf '#!/bin/sh\nexit 101\n' >"$policy" && chmod 755 "$policy" && made_policy=1
  fi
  local rc=0
  export DEBIAN_FRONTEND=noninteractive
  { apt-get update -qq && apt-get install -y -qq slurmctld slurmd slurm-client munge; } >&2 || rc=$?
  [[ $made_policy -eq 1 ]] && rm -f "$policy"
  return $rc
}

# a TCP port nobody listens on (the test cluster must not meet a real one on 6817/6818)
_slurm_free_port() {
  local p
  for _ in $(seq 1 200); do
    p=$((20000 + RANDOM % 40000))
    [[ " ${_SLURM_PORTS_TAKEN:-} " == *" $p "* ]] && continue
    if command -v ss >/dev/null 2>&1; then
      ss -Htln "sport = :$p" 2>/dev/null | grep -q . && continue
    else
      (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null && continue
    fi
    echo "$p"
    return 0
  done
  return 1
}

# wait up to $1 seconds for the command "$2..." to succeed
_slurm_wait_for() {
  local secs=$1
  shift
  local deadline=$((SECONDS + secs))
  until "$@" >/dev/null 2>&1; do
    ((SECONDS >= deadline)) && return 1
    sleep 0.2
  done
}

_slurm_node_idle() {
  local state
  state=$(sinfo -h -N -n "$SLURM_TEST_NODE" -o '%T' 2>/dev/null) || return 1
  [[ $state == idle ]]
}

_slurm_pid_alive() { [[ -n ${1:-} ]] && kill -0 "$1" 2>/dev/null; }

slurm_up() {
  local t0=$SECONDS
  slurm_ensure_installed || { _slurm_log "install failed"; return 1; }
  PATH=$PATH:/usr/sbin:/sbin
  local dir=${1:-}
  if [[ -z $dir ]]; then
    dir=$(mktemp -d "${TMPDIR:-/tmp}/granseg-slurm.XXXXXX") || return 1
  fi
  mkdir -p "$dir" && dir=$(cd "$dir" && pwd) || return 1
  export SLURM_TEST_DIR=$dir
  # munged wants the socket's directories searchable by everyone, the key's not writable
  chmod 755 "$dir"
  mkdir -p "$dir"/{etc,munge,state,spool,log,run}
  chmod 755 "$dir/munge"
  : >"$dir/run/pids"

  # --- munge: a key of our own, our own socket
  local m=$dir/munge
  if [[ ! -s $m/munge.key ]]; then
    (umask 077 && dd if=/dev/urandom of="$m/munge.key" bs=1024 count=1 status=none) || return 1
  fi
  chmod 600 "$m/munge.key"
  munged --foreground --key-file="$m/munge.key" --socket="$m/munge.socket" \
    --pid-file="$m/munged.pid" --seed-file="$m/munged.seed" --log-file="$dir/log/munged.log" \
    --num-threads=4 </dev/null >>"$dir/log/munged.log" 2>&1 &
  SLURM_MUNGED_PID=$!
  echo "munged $SLURM_MUNGED_PID" >>"$dir/run/pids"
  if ! _slurm_wait_for 10 _slurm_munge_ok "$m/munge.socket"; then
    _slurm_log "munged did not come up (log: $dir/log/munged.log)"
    tail -n 5 "$dir/log/munged.log" >&2
    return 1
  fi

  # --- the config
  local node ctld_port slurmd_port mem
  node=$(hostname -s)
  _SLURM_PORTS_TAKEN=''
  ctld_port=$(_slurm_free_port) && _SLURM_PORTS_TAKEN=$ctld_port
  if [[ -z $ctld_port ]] || ! slurmd_port=$(_slurm_free_port); then
    _slurm_log "no free TCP port found"
    return 1
  fi
  mem=$(awk '/^MemTotal:/ { m = int($2 / 1024 * 0.8); print (m > 500 ? m : 500) }' /proc/meminfo)
  sed -e "s|@NODENAME@|$node|g" -e "s|@CTLD_PORT@|$ctld_port|g" -e "s|@SLURMD_PORT@|$slurmd_port|g" \
    -e "s|@MUNGE_SOCKET@|$m/munge.socket|g" -e "s|@STATE_DIR@|$dir/state|g" \
    -e "s|@SPOOL_DIR@|$dir/spool|g" -e "s|@RUN_DIR@|$dir/run|g" -e "s|@LOG_DIR@|$dir/log|g" \
    -e "s|@ETC_DIR@|$dir/etc|g" -e "s|@REAL_MEMORY_MB@|$mem|g" \
    "$SLURM_LIB_DIR/slurm.conf.in" >"$dir/etc/slurm.conf" || return 1
  if grep -q '@[A-Z_]*@' "$dir/etc/slurm.conf"; then
    _slurm_log "unfilled placeholder in slurm.conf: $(grep -o '@[A-Z_]*@' "$dir/etc/slurm.conf" | head -1)"
    return 1
  fi
  : >"$dir/etc/plugstack.conf"
  export SLURM_CONF=$dir/etc/slurm.conf
  export SLURM_TEST_NODE=$node

  # --- the daemons, in the foreground of a background job each: we know their PIDs
  slurmctld -D -f "$SLURM_CONF" </dev/null >>"$dir/log/slurmctld.out" 2>&1 &
  SLURM_CTLD_PID=$!
  echo "slurmctld $SLURM_CTLD_PID" >>"$dir/run/pids"
  if ! _slurm_wait_for 20 scontrol ping; then
    _slurm_log "slurmctld did not answer (log: $dir/log/slurmctld.log)"
    tail -n 5 "$dir/log/slurmctld.log" >&2
    return 1
  fi
  slurmd -D -f "$SLURM_CONF" -N "$node" </dev/null >>"$dir/log/slurmd.out" 2>&1 &
  SLURM_SLURMD_PID=$!
  echo "slurmd $SLURM_SLURMD_PID" >>"$dir/run/pids"
  if ! _slurm_wait_for 30 _slurm_node_idle; then
    _slurm_log "node $node not idle after 30 s: $(sinfo -h -N -o '%T %E' 2>&1) (log: $dir/log/slurmd.log)"
    tail -n 5 "$dir/log/slurmd.log" >&2
    return 1
  fi
  SLURM_UP_SECONDS=$((SECONDS - t0))
  _slurm_log "up in ${SLURM_UP_SECONDS} s: node $node idle, SLURM_CONF=$SLURM_CONF"
}

_slurm_munge_ok() { munge -n -S "$1" | unmunge -S "$1"; }

# PIDs of processes that belong to this test cluster's jobs: slurmstepd (it keeps our slurmd
# log open) and the jobs' processes (SLURM_CONF=ours and a SLURM_JOB_ID in their environment)
_slurm_job_pids() {
  local d p self=$$ log=$SLURM_TEST_DIR/log/slurmd.log
  for d in /proc/[0-9]*; do
    p=${d#/proc/}
    [[ $p == "$self" || $p == "$BASHPID" || $p == "${SLURM_SLURMD_PID:-}" || $p == "${SLURM_CTLD_PID:-}" || $p == "${SLURM_MUNGED_PID:-}" ]] && continue
    if grep -qzxF "SLURM_CONF=$SLURM_CONF" "$d/environ" 2>/dev/null; then
      grep -qz '^SLURM_JOB_ID=' "$d/environ" 2>/dev/null && echo "$p"
    elif [[ $(readlink "$d/exe" 2>/dev/null) == */slurmstepd ]] && _slurm_has_open "$p" "$log"; then
      echo "$p"
    fi
  done
}

_slurm_has_open() { # PID FILE: the process has FILE open
  local fd
  for fd in /proc/"$1"/fd/*; do
    [[ $(readlink "$fd" 2>/dev/null) == "$2" ]] && return 0
  done
  return 1
}

_slurm_ours() { # PID: alive, and its command line names our dir (no PID reuse)
  _slurm_pid_alive "$1" && grep -qaF -- "$SLURM_TEST_DIR" "/proc/$1/cmdline" 2>/dev/null
}

_slurm_stop_pid() { # NAME PID: SIGTERM, up to 10 s, then SIGKILL
  local name=$1 pid=$2 _i
  _slurm_ours "$pid" || return 0
  kill -TERM "$pid" 2>/dev/null
  for _i in $(seq 1 50); do
    _slurm_pid_alive "$pid" || break
    sleep 0.2
  done
  if _slurm_pid_alive "$pid"; then
    _slurm_log "$name ($pid) still there after 10 s: SIGKILL"
    kill -KILL "$pid" 2>/dev/null
  fi
  wait "$pid" 2>/dev/null || true
}

slurm_down() {
  if [[ -n ${1:-} ]]; then # another shell's cluster: its PIDs from DIR/run/pids
    SLURM_TEST_DIR=$(cd "$1" && pwd) || return 1
    export SLURM_CONF=$SLURM_TEST_DIR/etc/slurm.conf
    SLURM_MUNGED_PID=$(awk '$1 == "munged" { print $2 }' "$SLURM_TEST_DIR/run/pids")
    SLURM_CTLD_PID=$(awk '$1 == "slurmctld" { print $2 }' "$SLURM_TEST_DIR/run/pids")
    SLURM_SLURMD_PID=$(awk '$1 == "slurmd" { print $2 }' "$SLURM_TEST_DIR/run/pids")
  fi
  [[ -n ${SLURM_TEST_DIR:-} ]] || return 0
  PATH=$PATH:/usr/sbin:/sbin
  local pids
  if _slurm_ours "${SLURM_CTLD_PID:-}" && _slurm_ours "${SLURM_SLURMD_PID:-}"; then
    scancel --quiet --user="$(id -un)" 2>/dev/null || true
    # KillWait is 10 s: give the jobs that long to go
    local deadline=$((SECONDS + 20))
    while ((SECONDS < deadline)); do
      pids=$(_slurm_job_pids)
      [[ -z $pids ]] && break
      sleep 0.5
    done
  fi
  pids=$(_slurm_job_pids)
  if [[ -n $pids ]]; then
    _slurm_log "SIGKILL to leftover job processes: ${pids//$'\n'/ }"
    # shellcheck disable=SC2086
    kill -KILL $pids 2>/dev/null || true
  fi
  _slurm_stop_pid slurmd "${SLURM_SLURMD_PID:-}"
  _slurm_stop_pid slurmctld "${SLURM_CTLD_PID:-}"
  _slurm_stop_pid munged "${SLURM_MUNGED_PID:-}"
  SLURM_SLURMD_PID='' SLURM_CTLD_PID='' SLURM_MUNGED_PID=''
}

# --- helpers for tests

# FIELD of `scontrol show job -o ID` (ID may be JOBID or ARRAYJOBID_TASKID); first record
slurm_job_field() {
  scontrol show job -o "$1" 2>/dev/null | head -n 1 | tr ' ' '\n' | sed -n "s/^$2=//p" | head -n 1
}
