#!/usr/bin/env bash
# Bad input to es-train ends with one clear error line and a non-zero exit, never a crash or a hang.
set -u
program=$1
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

expect_error "--no-such-flag" --no-such-flag 3 --run-dir "$tmp/r1"
expect_error "steps" --steps abc --run-dir "$tmp/r2"
expect_error "--steps is given 2 times; give it once" --steps 5 --steps 6 --run-dir "$tmp/r2b"
expect_error "critics" --critics 1 --run-dir "$tmp/r3"
expect_error "es-std" --es-std weird --run-dir "$tmp/r4"
expect_error "unknown env 'Foo-v9'" --env Foo-v9 --run-dir "$tmp/r5"
expect_error "/nonexistent/models" --model-dir /nonexistent/models --run-dir "$tmp/r6"
mkdir -p "$tmp/bad-models"
echo '<mujoco><worldbody><body name="x"><geom type="capsule"' >"$tmp/bad-models/hopper.xml"
expect_error "hopper.xml" --model-dir "$tmp/bad-models" --run-dir "$tmp/r7"
expect_error "ppo" --algo ppo --run-dir "$tmp/r8"
expect_error "no run there" --resume "$tmp/never-ran"
expect_error "missing.toml" --config "$tmp/missing.toml" --run-dir "$tmp/r9"
expect_error "--threads must be at least 1" --threads 0 --run-dir "$tmp/r10"
expect_error "--gamma must be in [0, 1]" --gamma nan --run-dir "$tmp/r11"
expect_error "--es-alpha must be a finite number >= 0" --es-alpha nan --run-dir "$tmp/r12"
expect_error "--actor-lr must be a finite number > 0" --actor-lr -0.001 --run-dir "$tmp/r13"
expect_error "tau" --tau 2 --run-dir "$tmp/r14"
expect_error "--actor-critics must be between 0 (all) and --critics" --actor-critics 3 --run-dir "$tmp/r15"
for d in r5 r6 r7 r8 r11 r12 r13 r14 r15; do
  if [ -e "$tmp/$d" ]; then echo "FAIL: a refused run left $tmp/$d behind"; failures=$((failures + 1)); fi
done

# stopped PID SECONDS: true once PID has exited (and been reaped, its status in $stop_status) within SECONDS.
stopped() {
  for _ in $(seq $(($2 * 10))); do
    if ! kill -0 "$1" 2>/dev/null || [[ $(ps -o stat= -p "$1") == Z* ]]; then
      wait "$1"
      stop_status=$?
      return 0
    fi
    sleep 0.1
  done
  return 1
}
# expect_clean_stop SIGNAL: signals $pid, which must exit within 30 s with status 130, leaving a checkpoint.
expect_clean_stop() {
  kill "-$1" "$pid"
  if ! stopped "$pid" 30; then
    fail_check "es-train did not stop on SIG$1"
    kill -KILL "$pid"
  elif [ "$stop_status" != 130 ] || [ ! -s "$dir/checkpoints/latest.ckpt" ]; then
    fail_check "es-train stopped by SIG$1 exited with status $stop_status; checkpoints: $(ls "$dir/checkpoints")"
  else
    echo "ok: es-train stopped by SIG$1: status 130 and a checkpoint"
  fi
}
# long_run COMMAND...: COMMAND (es-train, perhaps wrapped) runs into $dir for days, in the background; returns once
# it is under way, its pid in $pid.
long_run() {
  "$@" --steps 100000000 --start-steps 100000000 --eval-episodes 1 --run-dir "$dir" >/dev/null 2>&1 &
  pid=$!
  for _ in $(seq 100); do [ -s "$dir/eval.csv" ] && break; sleep 0.1; done
}

# A run another es-train is running: the second is refused, and the first goes on untouched. Ctrl-C then stops the
# first, which checkpoints: a terminal's foreground job takes SIGINT (perl restores the default, which a script's
# background job lacks).
dir=$tmp/busy
# shellcheck disable=SC2016  # perl's own variables
long_run perl -e '$SIG{INT} = "DEFAULT"; exec @ARGV or die "exec: $!\n"' "$program"
expect_error "in use by another process (pid $pid)" --resume "$dir"
kill -0 "$pid" 2>/dev/null || fail_check "the running es-train died when a second one was refused"
expect_clean_stop INT

# A --resume refused by the run's checkpoint (another env) leaves the run as it was: its config.toml too, so a
# plain --resume still continues it.
cp "$dir/config.toml" "$tmp/config.before"
expect_error "checkpoint is td3 on Hopper-v2, this run is td3 on Walker2d-v2" --resume "$dir" --env Walker2d-v2
cmp -s "$dir/config.toml" "$tmp/config.before" || fail_check "a refused --resume rewrote the run's config.toml"

# Started with SIGINT ignored, as a script's background job is, es-train keeps it ignored, as Unix tools do (so
# es-launch alone takes Ctrl-C, and stops its processes in order). A closed terminal (SIGHUP) stops it cleanly.
dir=$tmp/background
# shellcheck disable=SC2016
long_run perl -e '$SIG{INT} = "IGNORE"; $SIG{HUP} = "DEFAULT"; exec @ARGV or die "exec: $!\n"' "$program"
kill -INT "$pid"
if stopped "$pid" 1; then fail_check "es-train started with SIGINT ignored stopped on SIGINT (status $stop_status)"
else expect_clean_stop HUP; fi

# A run killed before its first checkpoint, resumed, starts again from step 0 in its directory (rather than being
# refused by --resume for want of a checkpoint and by --run-dir for holding a run), and writes the rows a run
# never stopped writes.
dir=$tmp/unchecked
short=(--steps 1200 --start-steps 1000 --eval-every 600 --eval-episodes 1 --threads 1)
"$program" "${short[@]}" --run-dir "$tmp/whole" >/dev/null 2>&1 || fail_check "the reference run failed"
long_run "$program" --checkpoint-every 0
kill -KILL "$pid"
stopped "$pid" 30
if "$program" --resume "$dir" "${short[@]}" >"$tmp/out" 2>&1; then
  grep -q "no checkpoint yet .* starts again from step 0" "$tmp/out" || fail_check "the resume did not say it starts again"
  cut -d, -f1,2,4- "$dir/eval.csv" >"$tmp/eval.resumed"
  cut -d, -f1,2,4- "$tmp/whole/eval.csv" >"$tmp/eval.whole"
  cmp -s "$tmp/eval.resumed" "$tmp/eval.whole" || fail_check "the restarted run's eval.csv differs from a whole run's"
  echo "ok: a run killed before its first checkpoint, resumed, started again and wrote a whole run's eval.csv"
else
  fail_check "resuming a run killed before its first checkpoint failed: $(tail -n 1 "$tmp/out")"
fi

# A run whose training diverges (learning rates far too high) ends with the reason, in log.txt too, before anything
# acts on or writes the diverged state: its last checkpoint, resumed with sane rates, trains on.
dir=$tmp/diverged
reckless=(--steps 3000 --start-steps 1000 --checkpoint-every 1000 --eval-every 1000 --eval-episodes 1 --threads 1)
timeout 60 "$program" "${reckless[@]}" --run-dir "$dir" --critic-lr 10000 --actor-lr 10000 >"$tmp/out" 2>&1
rc=$?
if [ $rc -ne 3 ] || ! grep -q "^es-train: error: training diverged at update [0-9]*: " "$tmp/out"; then
  fail_check "a diverging es-train exited with status $rc: $(tail -n 1 "$tmp/out")"
elif ! grep -q "\[error\] training diverged at update" "$dir/log.txt"; then
  fail_check "log.txt does not say why the diverged run ended"
elif ! timeout 60 "$program" --resume "$dir" --steps 1500 --critic-lr 3e-4 --actor-lr 3e-4 >"$tmp/out" 2>&1 ||
  ! grep -q "resumed from .* at 1000 steps" "$tmp/out"; then
  fail_check "the diverged run did not resume from its checkpoint: $(tail -n 1 "$tmp/out")"
else
  echo "ok: $(grep -o 'training diverged at update [0-9]*: [a-z_ 0-9]* is [-a-z]*' "$dir/log.txt"), resumed from 1000 steps"
fi

# Runs a short es-train into $tmp/NAME and checks that its config.toml holds each KEY line (a grep -x pattern).
# Usage: expect_config NAME "KEY ..." <es-train flags>
expect_config() {
  local name=$1 keys=$2
  shift 2
  if "$program" "$@" --eval-episodes 1 --threads 1 --run-dir "$tmp/$name" >/dev/null 2>&1; then
    local key
    for key in $keys; do  # split on spaces; a key's brackets are escaped, so no file name can match them
      grep -qx "$key" "$tmp/$name/config.toml" || fail_check "$name run: config.toml lacks $key"
    done
  else
    fail_check "es-train $* failed"
  fi
}

# bench/td3-paper.toml sets the TD3 paper's settings, and a flag given beside it wins over the file.
paper="$(dirname "${BASH_SOURCE[0]}")/../../bench/td3-paper.toml"
expect_config paper 'hidden="\[400,300\]" actor-lr=0.001 critic-lr=0.001 batch-size=100 start-steps=500' \
  --config "$paper" --start-steps 500 --steps 600 --eval-every 300
# config.toml records the values a run resolved, not the "algorithm's default" sentinels it was given.
expect_config redq \
  'critics=10 utd=20 policy-delay=20 target-subset=2 es-alpha=0 start-steps=5000 hidden="\[256,256\]"' \
  --algo redq --steps 300 --eval-every 300

if ! "$program" --help | grep -q -- "--es-alpha.*0.2"; then
  echo "FAIL: --help does not list --es-alpha with its default"
  failures=$((failures + 1))
fi
finish_checks es-train
