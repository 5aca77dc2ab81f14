#!/usr/bin/env bash
# (f) An actor for another env than the replay's is refused at the handshake: it exits at once with one clear
# error line naming both envs, and the replay, which counts the refusal, serves on.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

base=$(free_base_port 3) || fail "no free ports for this scenario"
actors=tcp://127.0.0.1:$base
spawn replay "$replay_bin" "${flags[@]}" --actor-bind "$actors" --learner-bind "tcp://127.0.0.1:$((base + 1))"

spawn actor "$actor_bin" "${flags[@]}" --env Hopper-v3 --actor-id 7 --replay "$actors" \
  --learner "tcp://127.0.0.1:$((base + 2))"
finish actor 30
log=$tmp/actor.log
[ "$exit_status" != 124 ] || fail "the mismatched actor did not exit within 30 s"
[ "$exit_status" != 0 ] || fail "the mismatched actor exited with status 0"
errors=$(grep -c 'error' "$log")
[ "$errors" = 1 ] || fail "the mismatched actor printed $errors error lines, not 1"
grep -q "^es-actor: error: es-replay at $actors refused this actor: env differs: .*'Hopper-v2'.*'Hopper-v3'" "$log" ||
  fail "the error line does not name both envs: $(grep error "$log")"
ok "the mismatched actor exited with status $exit_status: $(grep error "$log")"

wait_until 10 "es-replay logs the refusal" grep -q "refused incompatible message from actor 'actor-7'" "$tmp/replay.log"
alive replay || fail "es-replay died refusing an actor"
ok "es-replay counted the refusal and serves on"
echo "PASS"
