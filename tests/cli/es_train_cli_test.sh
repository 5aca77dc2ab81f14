#!/usr/bin/env bash
# Bad input to es-train ends with one clear error line and a non-zero exit, never a crash or a hang.
set -u
es_train=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0

# expect_error NEEDLE ARGS...: non-zero exit (not a signal), exactly one stderr line, containing NEEDLE.
expect_error() {
  local needle=$1
  shift
  timeout 30 "$es_train" "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  local lines
  lines=$(grep -c . "$tmp/err")
  if [ $rc -eq 0 ] || [ $rc -ge 124 ] || [ "$lines" -ne 1 ] || ! grep -qiF -- "$needle" "$tmp/err"; then
    echo "FAIL: es-train $* -> rc=$rc, $lines stderr lines (want 1 containing '$needle'):"
    sed 's/^/    /' "$tmp/err"
    failures=$((failures + 1))
  else
    echo "ok: es-train $* -> rc=$rc: $(cat "$tmp/err")"
  fi
}

expect_error "--no-such-flag" --no-such-flag 3 --run-dir "$tmp/r1"
expect_error "steps" --steps abc --run-dir "$tmp/r2"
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
for d in r5 r6 r7 r8 r11 r12 r13 r14; do
  if [ -e "$tmp/$d" ]; then echo "FAIL: a refused run left $tmp/$d behind"; failures=$((failures + 1)); fi
done

if ! "$es_train" --help | grep -q -- "--es-alpha.*0.2"; then
  echo "FAIL: --help does not list --es-alpha with its default"
  failures=$((failures + 1))
fi
[ $failures -eq 0 ] && echo "all es-train CLI checks passed"
exit $failures
