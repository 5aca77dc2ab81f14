#!/usr/bin/env bash
# (k) An actor of an es-launch run dies (kill -9) after running a while: es-launch starts it again under its id,
# and it rejoins; one that dies within 10 s of its start is left down (a startup error would only fail again).
# Then es-replay dies (kill -9): es-launch starts it again from its last snapshot, and the learner and the actor
# left reconnect and train on.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

run=$tmp/run
base=$(free_base_port 3) || fail "no free ports for this scenario"
spawn launch bash "$src/deploy/es-launch" --actors 2 --restarts 1 --bin "$build" --run-dir "$run" \
  --base-port "$base" --actor-args "--status-every 1" --replay-args "--snapshot-every-s 1" \
  -- "${flags[@]}" --steps 100000000
log=$run/logs/actor-1.log
kill_actor_1() { kill -KILL "$(pgrep -f -- "es-actor .*--actor-id 1 --replay tcp://127.0.0.1:$base ")"; }
connections() { grep -c "connected to es-replay" "$log" 2>/dev/null || echo 0; }
connections_reach() { [ "$(connections)" -ge "$1" ]; }
said() { grep -q "$1" "$tmp/launch.log"; }
# Batches acked by the process that connected second, as its status lines say (0 before any).
acked_by_second() {
  awk '/connected to es-replay/ { n++ } n == 2 && match($0, /[0-9]+ batches acked/) { a = substr($0, RSTART) + 0 }
       END { print a + 0 }' "$log"
}
second_acked() { [ "$(acked_by_second)" -gt 0 ]; }

wait_until 60 "actor-1 has batches acknowledged" acked_exceed "$log" 0
sleep 10  # past the 10 s within which a failure is taken for a startup error
kill_actor_1
wait_until 20 "es-launch starts actor-1 again" said "starting actor-1 again (restart 1 of at most 1)"
wait_until 30 "the new actor-1 connects" connections_reach 2
wait_until 8 "the new actor-1 has batches acknowledged" second_acked
ok "actor-1, killed, was started again and rejoined: $(acked_by_second) batches acked since"

kill_actor_1
wait_until 20 "es-launch leaves the quickly failed actor-1 down" said "actor-1 failed [0-9]* s after its start"
sleep 1
[ "$(connections)" = 2 ] || fail "actor-1 was started a third time"
ok "killed again within 10 s of its start, actor-1 was left down: $(grep -o 'actor-1 failed.*' "$tmp/launch.log")"

updates() { csv_last "$run/train.csv" updates; }
before=$(updates)
kill -KILL "$(pgrep -f -- "es-replay .*--actor-bind tcp://127.0.0.1:$base ")"
wait_until 20 "es-launch starts es-replay again" said "starting es-replay again (restart 1 of at most 1)"
wait_until 20 "the new es-replay restores the snapshot" grep -q "restored [0-9]* transitions" "$run/logs/replay.log"
wait_until 60 "the learner trains on (500 updates past $before)" updates_reach "$run/train.csv" $((before + 500))
ok "es-replay, killed, was started again from $(grep -o 'restored [0-9]* transitions' "$run/logs/replay.log"), and" \
  "the learner trained on: $before -> $(updates) updates"

kill -TERM "${pid_of[launch]}"
finish launch 60
[ "$exit_status" = 130 ] || fail "es-launch exited with status $exit_status"
echo "PASS"
