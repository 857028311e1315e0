#!/usr/bin/env bash
# End-to-end test of the figure pipeline on a real Slurm: a single-node cluster on localhost
# (tests/cluster/slurm_lib.sh) runs `granseg figures submit --quality smoke`, while one running
# array task is requeued (`scontrol requeue`) and another one's granseg is killed (`kill -9`);
# every figure and cache file must come out byte-identical to a local `cargo xtask figures` run
# (made at the same time, in the background). Every wait is bounded; the daemons are stopped
# by their PIDs on any exit.
#
#   tests/cluster/slurm_e2e.sh           # from anywhere; exit 0 on success
#
# The last line of output is a one-line summary, or says what failed. Environment:
#   SLURM_E2E_NO_BUILD=1        skip `cargo build --release -p granseg -p xtask`
#   SLURM_E2E_KEEP=1            keep the temp dir on success too (it is kept on failure)
#   SLURM_E2E_MAX_TASK_MINUTES  --max-task-minutes of the submission (default 0.15)
#   SLURM_E2E_MAX_ARRAY_SIZE    --max-array-size of the submission (default 3: arrays of two
#                               tasks); empty: the cluster's MaxArraySize (1001, Slurm's default)
#   SLURM_E2E_TIMEOUT_S         longest wait for the jobs (default 1200)
#   SLURM_E2E_SUBMIT_ARGS       further arguments of `granseg figures submit` (word-split)
set -uo pipefail

ROOT=$(cd "$(dirname "$0")/../.." && pwd)
# shellcheck source=tests/cluster/slurm_lib.sh
source "$ROOT/tests/cluster/slurm_lib.sh"

T0=$SECONDS
RESULT="slurm e2e: FAILED: stopped before the end"
TMP=
LOCAL_PID=

say() { printf '[%4d s] %s\n' "$((SECONDS - T0))" "$*"; }
fail() {
  RESULT="slurm e2e: FAILED: $*"
  exit 1
}

# shellcheck disable=SC2317 # finish runs from the EXIT trap
finish() {
  local rc=$?
  trap - EXIT INT TERM
  if [[ -n ${LOCAL_PID:-} ]] && kill -0 "$LOCAL_PID" 2>/dev/null; then
    kill -TERM "$LOCAL_PID" 2>/dev/null
    wait "$LOCAL_PID" 2>/dev/null
  fi
  if [[ -n ${SLURM_TEST_DIR:-} ]]; then
    if [[ $rc -ne 0 ]]; then
      # what the cluster saw, for the log of a failed run
      {
        echo "--- jobs"
        squeue -a -o '%i %T %r %M' 2>&1 | head -n 40
        echo "--- slurmctld.log (last 15 lines)"
        tail -n 15 "$SLURM_TEST_DIR/log/slurmctld.log" 2>&1
        if [[ -n $TMP && -d $TMP/slurm/logs ]]; then
          local f
          for f in "$TMP"/slurm/logs/*; do
            [[ -f $f ]] || continue
            echo "--- $f (last 8 lines)"
            tail -n 8 "$f"
          done 2>/dev/null | tail -n 120
        fi
      } >&2
    fi
    slurm_down >>"$SLURM_TEST_DIR/log/slurm_down.log" 2>&1
  fi
  if [[ -n $TMP ]]; then
    if [[ $rc -eq 0 && -z ${SLURM_E2E_KEEP:-} ]]; then
      rm -rf "$TMP"
    else
      echo "slurm e2e: kept $TMP (logs in $TMP/cluster/log, $TMP/slurm/logs)" >&2
    fi
  fi
  [[ $rc -ne 0 && $RESULT != *FAILED* ]] && RESULT="slurm e2e: FAILED (exit $rc)"
  echo "$RESULT"
  exit "$rc"
}

trap finish EXIT
trap 'fail "interrupted"' INT TERM

# `scontrol show job -o ID` as lines "JOBID ARRAYJOBID ARRAYTASKID STATE RUNSECONDS RESTARTS"
# (one per array task; ARRAYJOBID/ARRAYTASKID are - for a plain job)
jobs_table() {
  scontrol show job -o "$1" 2>/dev/null | awk '{
    id = ""; aj = "-"; at = "-"; st = ""; rt = ""; rs = 0
    for (i = 1; i <= NF; i++) {
      split($i, kv, "=")
      if (kv[1] == "JobId") id = kv[2]
      else if (kv[1] == "ArrayJobId") aj = kv[2]
      else if (kv[1] == "ArrayTaskId") at = kv[2]
      else if (kv[1] == "JobState") st = kv[2]
      else if (kv[1] == "RunTime") rt = kv[2]
      else if (kv[1] == "Restarts") rs = kv[2]
    }
    d = 0; t = rt
    if (index(t, "-")) { split(t, dp, "-"); d = dp[1]; t = dp[2] }
    n = split(t, hms, ":")
    secs = d * 86400 + (n == 3 ? hms[1] * 3600 + hms[2] * 60 + hms[3] : hms[1] * 60 + hms[2])
    if (id != "") print id, aj, at, st, secs, rs
  }'
}

all_tasks() { # every array task and the assembly: the jobs_table lines
  local a
  for a in "${ARRAYS[@]}"; do jobs_table "$a"; done
  jobs_table "$ASSEMBLE"
}

# A running array task (not in $1, a list of JOBIDs) that has run at least $2 s, as its
# jobs_table line; with $3 = master, only the task whose job id is the array's (the task of
# an array that Slurm starts last).
running_task() {
  local exclude=" ${1:-} " min=$2 want=${3:-}
  local id aj at st secs rs
  while read -r id aj at st secs rs; do
    [[ $aj == - || $st != RUNNING || $at == *[-,]* ]] && continue
    [[ $exclude == *" $id "* ]] && continue
    ((secs >= min)) || continue
    [[ $want == master && $id != "$aj" ]] && continue
    echo "$id $aj $at $st $secs $rs"
    return 0
  done < <(for a in "${ARRAYS[@]}"; do jobs_table "$a"; done)
  return 1
}

# the PID of the granseg process of job $1 (scontrol listpids; its executable is ours)
granseg_pid() {
  local p exe
  for p in $(scontrol listpids "$1" 2>/dev/null | awk 'NR > 1 && $1 ~ /^[0-9]+$/ { print $1 }'); do
    exe=$(readlink "/proc/$p/exe" 2>/dev/null) || continue
    if [[ $exe == "$GRANSEG" ]] && grep -qaF 'task' "/proc/$p/cmdline" 2>/dev/null; then
      echo "$p"
      return 0
    fi
  done
  return 1
}

# ---------------------------------------------------------------- a. build
cd "$ROOT" || fail "cannot cd to $ROOT"
TMP=$(mktemp -d "${TMPDIR:-/tmp}/granseg-e2e.XXXXXX") || fail "mktemp"
chmod 755 "$TMP"
if [[ -z ${SLURM_E2E_NO_BUILD:-} ]]; then
  say "cargo build --release -p granseg -p xtask"
  t=$SECONDS
  timeout 1800 cargo build --release -p granseg -p xtask >"$TMP/build.log" 2>&1 ||
    { tail -n 30 "$TMP/build.log" >&2; fail "cargo build --release -p granseg -p xtask"; }
  say "built in $((SECONDS - t)) s"
fi
GRANSEG=$(readlink -f "$ROOT/target/release/granseg")
[[ -x $GRANSEG ]] || fail "no $ROOT/target/release/granseg (build it, or unset SLURM_E2E_NO_BUILD)"
"$GRANSEG" figures submit --help >/dev/null 2>&1 || fail "granseg has no 'figures submit' command"

# ---------------------------------------------------------------- b. Slurm
say "starting Slurm in $TMP/cluster"
t=$SECONDS
slurm_up "$TMP/cluster" || fail "starting Slurm (munged, slurmctld, slurmd: logs in $TMP/cluster/log)"
UP_S=$((SECONDS - t))
say "Slurm up in ${UP_S} s: $(sinfo -h -o '%P %a %D %T %c CPUs' | head -n 1); MaxArraySize=$(scontrol show config | awk '$1 == "MaxArraySize" { print $3 }')"

# ---------------------------------------------------------------- c. local reference
# In the background, beside the Slurm jobs: the two single-core assemblies overlap.
# (timeout leads a process group of its own and passes a TERM on to all of it.)
say "local reference in the background: cargo xtask figures --quality smoke --jobs 2"
LOCAL_T0=$SECONDS
timeout 1200 cargo xtask figures --quality smoke --out "$TMP/local" --jobs 2 --quiet >"$TMP/local.log" 2>&1 &
LOCAL_PID=$!

# ---------------------------------------------------------------- d. submission
M=${SLURM_E2E_MAX_TASK_MINUTES:-0.15}
# Arrays of two tasks: several arrays and a multi-job dependency, and both tasks that start
# first are their array's own task (job id = array id), the one whose script must be careful.
MAS=${SLURM_E2E_MAX_ARRAY_SIZE-3}
say "granseg figures submit --quality smoke --max-task-minutes $M${MAS:+ --max-array-size $MAS}"
# shellcheck disable=SC2086
timeout 300 "$GRANSEG" figures submit --quality smoke --out "$TMP/slurm" --max-task-minutes "$M" \
  ${MAS:+--max-array-size "$MAS"} ${SLURM_E2E_SUBMIT_ARGS:-} >"$TMP/submit.out" 2>"$TMP/submit.err" ||
  { rc=$?; cat "$TMP/submit.err" >&2; fail "granseg figures submit exited with $rc"; }
sed 's/^/    /' "$TMP/submit.err" | tail -n 12
ARRAYS=()
TASKS=0
ASSEMBLE=
while read -r kind id n rest; do
  case $kind in
    array)
      [[ $id =~ ^[0-9]+$ && $n =~ ^[0-9]+$ ]] || fail "submit printed a bad line: array $id $n $rest"
      ARRAYS+=("$id")
      TASKS=$((TASKS + n))
      ;;
    assemble)
      [[ $id =~ ^[0-9]+$ ]] || fail "submit printed a bad line: assemble $id"
      ASSEMBLE=$id
      ;;
    *) fail "submit printed an unexpected line: $kind $id $n $rest" ;;
  esac
done <"$TMP/submit.out"
[[ ${#ARRAYS[@]} -ge 1 && -n $ASSEMBLE ]] || fail "submit printed no 'array JOBID TASKS' or no 'assemble JOBID' line"
((TASKS >= 2)) || fail "$TASKS array task: the test needs two (a smaller SLURM_E2E_MAX_TASK_MINUTES than $M)"
RUNS=$(grep -c '^\[\[run\]\]' "$TMP/slurm/plan.toml" 2>/dev/null) || fail "no [[run]] in $TMP/slurm/plan.toml"
say "submitted ${#ARRAYS[@]} arrays (${ARRAYS[*]}) of $TASKS tasks for $RUNS runs; assembly $ASSEMBLE"
[[ $(scontrol show job -o "$ASSEMBLE" | grep -o 'Dependency=[^ ]*') == *afterok* ]] ||
  fail "the assembly job $ASSEMBLE has no afterok dependency"

# ---------------------------------------------------------------- e. chaos
DEADLINE=$((SECONDS + ${SLURM_E2E_TIMEOUT_S:-1200}))
REQUEUED='' KILLED=''

# A running array task not in $1 that has run for $2 s (with a granseg process if $3 = pid),
# as "JOBID NAME SECONDS [PID]". Preferably an array's own task (whose job id is the array's, the
# task of an array that Slurm starts last): its script must requeue ARRAYJOBID_TASKID, never
# $SLURM_JOB_ID, which names the whole array there. Another task after 20 s of looking.
pick_task() {
  local exclude=$1 min=$2 want_pid=${3:-} t=$SECONDS line id aj at secs pid=''
  while :; do
    ((SECONDS < DEADLINE)) || return 1
    line=$(running_task "$exclude" "$min" master) || line=''
    if [[ -z $line ]] && ((SECONDS - t > 20)); then
      line=$(running_task "$exclude" "$min") || line=''
    fi
    if [[ -n $line ]]; then
      read -r id aj at _ secs _ <<<"$line"
      if [[ -z $want_pid ]] || pid=$(granseg_pid "$id"); then
        echo "$id ${aj}_$at $secs $pid"
        return 0
      fi
    fi
    # nothing left to pick?
    [[ -n $(for a in "${ARRAYS[@]}"; do jobs_table "$a"; done | awk '$4 == "PENDING" || $4 == "RUNNING"') ]] || return 2
    sleep 0.3
  done
}

# e1. requeue a task that has run a few seconds
pick=$(pick_task "" 3) || fail "no array task ran for 3 s (all done or time is up): nothing to requeue"
read -r REQUEUED REQUEUED_NAME secs _ <<<"$pick"
say "scontrol requeue $REQUEUED_NAME (job $REQUEUED, running for $secs s)"
scontrol requeue "$REQUEUED_NAME" || fail "scontrol requeue $REQUEUED_NAME"

# e2. kill -9 the granseg of another running task
pick=$(pick_task "$REQUEUED" 1 pid) ||
  fail "no second array task with a granseg process (all done or time is up): nothing to kill"
read -r KILLED KILLED_NAME secs pid <<<"$pick"
say "kill -9 $pid: the granseg of $KILLED_NAME (job $KILLED, running for $secs s)"
kill -KILL "$pid" || fail "kill -9 $pid (granseg of $KILLED_NAME)"

# ---------------------------------------------------------------- f. wait for the jobs
say "waiting for every job (at most $((DEADLINE - SECONDS)) s)"
last=
while :; do
  table=$(all_tasks)
  active=$(awk '$4 ~ /^(PENDING|RUNNING|CONFIGURING|COMPLETING|REQUEUED|REQUEUE_HOLD|REQUEUE_FED|RESIZING|SUSPENDED)$/' <<<"$table" | wc -l)
  [[ -z $table ]] && fail "scontrol shows none of the jobs (${ARRAYS[*]} $ASSEMBLE)"
  [[ $active -eq 0 ]] && break
  ((SECONDS < DEADLINE)) || fail "jobs still pending or running after ${SLURM_E2E_TIMEOUT_S:-1200} s: $(squeue -h -o '%i:%T' | tr '\n' ' ')"
  now=$(squeue -h -o '%T' | sort | uniq -c | awk '{ printf "%s %s ", $1, $2 }')
  if [[ $now != "$last" ]]; then
    say "  $now"
    last=$now
  fi
  sleep 2
done
table=$(all_tasks)
asm_state=$(awk -v j="$ASSEMBLE" '$1 == j { print $4 }' <<<"$table")
bad=$(awk -v j="$ASSEMBLE" '$1 != j && $4 != "COMPLETED" { printf "%s_%s(%s) ", $2, $3, $4 }' <<<"$table")
[[ -z $bad ]] || fail "array tasks that did not complete: $bad"
[[ $asm_state == COMPLETED ]] ||
  fail "the assembly job $ASSEMBLE ended ${asm_state:-?} (log: $TMP/slurm/logs/assemble_$ASSEMBLE.out)"
for j in "$REQUEUED" "$KILLED"; do
  rs=$(awk -v j="$j" '$1 == j { print $6 }' <<<"$table")
  [[ ${rs:-0} -ge 1 ]] || fail "job $j was requeued or killed but Slurm shows Restarts=${rs:-?} (it did not run again)"
done
ntasks=$(awk -v j="$ASSEMBLE" '$1 != j' <<<"$table" | wc -l)
[[ $ntasks -eq $TASKS ]] || fail "Slurm shows $ntasks array tasks, submit said $TASKS"
say "every job COMPLETED; $REQUEUED_NAME and $KILLED_NAME ran again"
# checked after the comparison, so that a failure says whether the files came out right anyway
others=$(awk -v a="$REQUEUED" -v b="$KILLED" '$1 != a && $1 != b && $6 > 0 { printf "%s_%s(Restarts=%s) ", $2, $3, $6 }' <<<"$table")

say "waiting for the local reference"
wait "$LOCAL_PID"
rc=$?
LOCAL_PID=''
[[ $rc -eq 0 ]] || {
  tail -n 20 "$TMP/local.log" >&2
  fail "local reference (cargo xtask figures --quality smoke) exited with $rc$([[ $rc -eq 124 ]] && echo ' (timed out after 1200 s)'): see $TMP/local.log"
}
say "local reference done $((SECONDS - LOCAL_T0)) s after its start"

# ---------------------------------------------------------------- g. compare
cmp_dirs() { # DIR_A DIR_B PATTERN: same set of files, each byte-identical; prints the count
  local a=$1 b=$2 glob=$3 la lb f n=0
  la=$(find "$a" -maxdepth 1 -type f -name "$glob" -printf '%f\n' 2>/dev/null | sort)
  lb=$(find "$b" -maxdepth 1 -type f -name "$glob" -printf '%f\n' 2>/dev/null | sort)
  if [[ $la != "$lb" ]]; then
    echo "different sets of $glob: only local: $(comm -23 <(echo "$la") <(echo "$lb") | tr '\n' ' ')only slurm: $(comm -13 <(echo "$la") <(echo "$lb") | tr '\n' ' ')" >&2
    return 1
  fi
  for f in $la; do
    cmp -s "$a/$f" "$b/$f" || { echo "$f differs: cmp $a/$f $b/$f" >&2; return 1; }
    n=$((n + 1))
  done
  echo "$n"
}
[[ -n $(cd "$TMP/local" && ls -1 -- *.h5 2>/dev/null) ]] || fail "the local reference wrote no ID.h5"
NFIG=$(cmp_dirs "$TMP/local" "$TMP/slurm" '*.h5') || fail "figures (ID.h5) of local and Slurm runs differ"
NCACHE=$(cmp_dirs "$TMP/local/cache" "$TMP/slurm/cache" '*.h5') || fail "cache files (cache/KEY.h5) of local and Slurm runs differ"
[[ $NCACHE -eq $RUNS ]] || fail "$NCACHE cache files for $RUNS runs"
if NPNG=$(cmp_dirs "$TMP/local" "$TMP/slurm" '*.png' 2>/dev/null); then
  PNGS="$NPNG PNGs identical too"
else
  PNGS="some PNGs differ: not checked"
fi
say "$NFIG figures and $NCACHE cache files byte-identical ($PNGS)"
[[ -z $others ]] || fail "tasks that nobody requeued or killed ran again: ${others% } (a job script that requeued its whole array: \
\`scontrol requeue \$SLURM_JOB_ID\` in the array task whose job id is the array's; requeue \${SLURM_ARRAY_JOB_ID}_\${SLURM_ARRAY_TASK_ID}); the files were byte-identical all the same"

arrays="${#ARRAYS[@]} array$([[ ${#ARRAYS[@]} -ne 1 ]] && echo s)"
RESULT="slurm e2e: $RUNS runs in $TASKS tasks ($arrays), 1 requeued ($REQUEUED_NAME), 1 killed ($KILLED_NAME), $NFIG figures and $NCACHE cache files byte-identical, Slurm up in $UP_S s, $((SECONDS - T0)) s"
exit 0
