#!/usr/bin/env bash
# (f) An actor for another env than the replay's is refused at the handshake: it exits at once with one clear
# error line naming both envs, and the replay, which counts the refusal, serves on; so is one whose model differs
# (the env digest). A second actor under an --actor-id a connected actor holds is refused for now, and says why;
# it is accepted once the holder is gone (here it stops answering, as a lost machine would).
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

wait_until 10 "es-replay logs the refusal" grep -q "refused incompatible message from actor 'actor-7/" "$tmp/replay.log"
alive replay || fail "es-replay died refusing an actor"
ok "es-replay counted the refusal and serves on"

# The same env id with another model (one foot's friction changed) steps differently: refused as clearly.
cp -r "$ES_MODEL_DIR" "$tmp/models"
sed -i 's/friction="2.0"/friction="1.9"/' "$tmp/models/hopper.xml"
spawn slippery "$actor_bin" "${flags[@]}" --model-dir "$tmp/models" --actor-id 8 --replay "$actors" \
  --learner "tcp://127.0.0.1:$((base + 2))"
finish slippery 30
[ "$exit_status" = 1 ] || fail "the actor with another model exited with status $exit_status"
grep -q "^es-actor: error: es-replay at $actors refused this actor: env digest differs: .*another model file" \
  "$tmp/slippery.log" || fail "the refusal does not name the env digest: $(grep error "$tmp/slippery.log")"
ok "the actor with another model was refused: $(grep -o 'env digest differs: [^(]*' "$tmp/slippery.log")"

weights=tcp://127.0.0.1:$((base + 2))
spawn holder "$actor_bin" "${flags[@]}" --actor-id 3 --replay "$actors" --learner "$weights"
wait_until 30 "the first actor-3 connects" grep -q "connected to es-replay" "$tmp/holder.log"
spawn second "$actor_bin" "${flags[@]}" --actor-id 3 --replay "$actors" --learner "$weights"
wait_until 30 "the second actor-3 is refused for now" \
  grep -q "refuses this actor for now: peer_id in use: 'actor-3' is held by another connected actor" "$tmp/second.log"
sleep 1
alive second || fail "the second actor-3 exited instead of waiting"
! grep -q "connected to es-replay" "$tmp/second.log" || fail "the second actor-3 was let in beside the first"
ok "a second actor-3 waits, refused: $(grep -o "peer_id in use: .*--actor-id" "$tmp/second.log" | head -n 1)"
# A stopped process answers no heartbeat, as a machine that vanished does not: the replay closes its connection
# after 10 s, and the id is free.
kill -STOP "${pid_of[holder]}"
stopped_at=$(date +%s)
wait_until 40 "the second actor-3 is accepted once the first stops answering" \
  grep -q "connected to es-replay" "$tmp/second.log"
ok "with the first actor-3 stopped, the second was accepted after $(($(date +%s) - stopped_at)) s"
kill -KILL "${pid_of[holder]}"
finish holder 10
kill -TERM "${pid_of[second]}"
finish second 30
echo "PASS"
