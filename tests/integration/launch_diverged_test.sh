#!/usr/bin/env bash
# (l) The learner of an es-launch run diverges (learning rates far too high) after running 10 s or more: es-launch
# does not start it again, as it would diverge again, and exits with its status, 3, saying how to go on.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

run=$tmp/run
base=$(free_base_port 3) || fail "no free ports for this scenario"
spawn launch bash "$src/deploy/es-launch" --actors 0 --restarts 1 --bin "$build" --run-dir "$run" \
  --base-port "$base" -- "${flags[@]}" --steps 100000000 --critic-lr 10000 --actor-lr 10000
# The learner trains only once an actor gives it data: started by hand 11 s on, past the 10 s within which a
# failure is taken for a startup error.
sleep 11
spawn actor "$actor_bin" "${flags[@]}" --actor-id 0 --replay "tcp://127.0.0.1:$base" \
  --learner "tcp://127.0.0.1:$((base + 2))"
finish launch 60
[ "$exit_status" = 3 ] || fail "es-launch exited with status $exit_status, not the diverged learner's 3"
grep -q "training diverged at update" "$run/logs/learner.log" || fail "the learner did not diverge"
! grep -q "starting es-learner again" "$tmp/launch.log" || fail "es-launch started the diverged learner again"
grep -q "es-launch: training diverged; continue from the last checkpoint with smaller learning rates" \
  "$tmp/launch.log" || fail "es-launch did not say how to go on: $(tail -n 3 "$tmp/launch.log")"
ok "$(grep -o 'training diverged at update [0-9]*: [a-z_ 0-9]* is [-a-z]*' "$run/logs/learner.log"); es-launch exited 3"
echo "PASS"
