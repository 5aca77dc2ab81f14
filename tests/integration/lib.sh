# shellcheck shell=bash
# Shared by the integration scenarios (sourced): the binaries, small training flags, a temporary directory,
# processes started in groups of their own and all killed on exit (even on failure), bounded waits and checks.
# Usage of a scenario: bash <scenario>_test.sh BUILD_DIR SOURCE_DIR
set -u
build=$1
src=$2
replay_bin=$build/replay/es-replay
learner_bin=$build/learner/es-learner
actor_bin=$build/actor/es-actor
for b in "$replay_bin" "$learner_bin" "$actor_bin"; do
  [ -x "$b" ] || { echo "FAIL: $b is not built"; exit 1; }
done

# Hopper-v2 (the default env), small and quick: tiny networks and batches; evaluations and logging rows come often.
buffer_size=50000
# shellcheck disable=SC2054  # 32,32 is one value
flags=(--hidden 32,32 --batch-size 64 --buffer-size "$buffer_size" --start-steps 500 --eval-every 2000
       --eval-episodes 1 --log-every 50 --seed 3)

tmp=$(mktemp -d "${TMPDIR:-/tmp}/es_integration.XXXXXX")
declare -A pid_of=()

cleanup() {
  local name
  exec 2>/dev/null  # bash reports each job it sees killed ("Killed ..."); here that is the point
  for name in "${!pid_of[@]}"; do kill -KILL -- "-${pid_of[$name]}" "${pid_of[$name]}"; done
  wait
  [ -n "${KEEP_TMP:-}" ] || rm -rf "$tmp"
}
trap cleanup EXIT

# spawn NAME COMMAND...: starts COMMAND in a process group of its own (so whatever it starts dies with it),
# output in $tmp/NAME.log.
spawn() {
  local name=$1 i mine
  shift
  setsid "$@" >"$tmp/$name.log" 2>&1 &
  pid_of[$name]=$!
  # Until the child has exec'd it is a copy of this shell, EXIT trap included (bash handles SIGTERM to run it): a
  # signal sent to it then would run cleanup, which removes $tmp. Its command line changes at the exec.
  mine=$(tr '\0' ' ' </proc/$$/cmdline)
  for ((i = 0; i < 5000; i++)); do
    [ "$(tr '\0' ' ' 2>/dev/null </proc/$!/cmdline)" != "$mine" ] && break
    sleep 0.001
  done
}

# The fields of /proc/PID/stat after the command name: state, ppid, pgid, ... (empty when there is no PID).
proc_stat() {
  local stat
  read -r stat 2>/dev/null <"/proc/$1/stat" || return 1
  echo "${stat##*) }"
}

# Running (a zombie, exited but not yet reaped, is not).
alive() {
  local fields
  fields=$(proc_stat "${pid_of[$1]}") && [ "${fields%% *}" != Z ]
}

# The processes of process group PGID still running.
group_members() {
  local d fields
  for d in /proc/[0-9]*; do
    fields=$(proc_stat "${d#/proc/}") || continue
    read -r state _ pgid _ <<<"$fields"
    [ "$pgid" = "$1" ] && [ "$state" != Z ] && echo "${d#/proc/}"
  done
}

# finish NAME SECONDS: waits for NAME to exit and sets $exit_status (124 when it had to be killed). Not in $( ):
# only this shell can reap its children.
finish() {
  local name=$1 secs=$2 pid=${pid_of[$1]}
  exit_status=124
  for _ in $(seq $((secs * 10))); do
    if alive "$name"; then
      sleep 0.1
      continue
    fi
    wait "$pid"
    exit_status=$?
    unset "pid_of[$name]"
    return
  done
  kill -KILL -- "-$pid" "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  unset "pid_of[$name]"
}

fail() {
  echo "FAIL: $*"
  local f
  for f in "$tmp"/*.log; do
    [ -f "$f" ] || continue
    echo "---- last lines of $(basename "$f")"
    tail -n 15 "$f"
  done
  exit 1
}

ok() { echo "ok: $*"; }

# wait_until SECONDS WHAT COMMAND...: polls COMMAND every 0.2 s until it succeeds; fails the test after SECONDS,
# or at once when a spawned process exits meanwhile (a scenario stops what it means to stop with finish).
wait_until() {
  local secs=$1 what=$2 name
  shift 2
  for _ in $(seq $((secs * 5))); do
    "$@" && return 0
    for name in "${!pid_of[@]}"; do
      alive "$name" && continue
      wait "${pid_of[$name]}"
      fail "$name exited with status $? while waiting for: $what"
    done
    sleep 0.2
  done
  fail "after ${secs} s: $what"
}

source "$(dirname "${BASH_SOURCE[0]}")/../../deploy/free_ports.sh"

# csv_last FILE COLUMN: the column's value in the last row (empty when there is none).
csv_last() {
  awk -F, -v col="$2" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == col) c = i; next } { v = $c } END { print v }' \
    "$1" 2>/dev/null
}

csv_rows() { [ -f "$1" ] && echo $(($(wc -l <"$1") - 1)) || echo 0; }

# Transitions acknowledged to an actor, summed over its starts, as the last status line of each says (each start
# begins with its random stream line): what the replay stored of it.
acked_transitions() {
  awk '/random stream/ { total += last; last = 0 } match($0, /\([0-9]+ transitions\)/) { last = substr($0, RSTART + 1) + 0 }
       END { print total + last }' "$1"
}
# What a buffer of the flags' --buffer-size holds of N transitions stored: the newest N, or as many as it has slots.
held_of() { echo $(($1 < buffer_size ? $1 : buffer_size)); }

# Conditions to wait for.
rows_reach() { [ "$(csv_rows "$1")" -ge "$2" ]; }                  # FILE N: the CSV has N rows
updates_reach() { [ "$(csv_last "$1" updates)" -ge "$2" ] 2>/dev/null; }  # TRAIN_CSV N: N updates
acked_exceed() { [ "$(actor_acked "$1")" -gt "$2" ]; }              # ACTOR_LOG N: over N batches acked
version_exceeds() { [ "$(actor_version "$1")" -gt "$2" ]; }         # ACTOR_LOG N: acting with a version over N

# The newest "policy version N" an actor's status lines report (0 before any).
actor_version() {
  grep -o 'policy version [0-9]*' "$1" 2>/dev/null | tail -n 1 | grep -o '[0-9]*$' || echo 0
}

# The newest "N batches acked" of an actor's status lines (0 before any).
actor_acked() {
  grep -o '[0-9]* batches acked' "$1" 2>/dev/null | tail -n 1 | grep -o '^[0-9]*' || echo 0
}
