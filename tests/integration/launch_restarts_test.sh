#!/usr/bin/env bash
# (k) An actor of an es-launch run dies (kill -9) after running a while: es-launch starts it again under its id,
# and it rejoins; one that dies within 10 s of its start is left down (a startup error would only fail again).
# Then es-replay dies (kill -9) before its first snapshot: es-launch starts it again from its journal, which holds
# every transition it stored, and the learner and the actor left reconnect and train on. Then es-learner dies (kill -9) well past its last checkpoint: es-launch starts it
# again from that checkpoint, and the actor acts with its weights, though their versions start below its own.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

run=$tmp/run
base=$(free_base_port 3) || fail "no free ports for this scenario"
spawn launch bash "$src/deploy/es-launch" --actors 2 --restarts 1 --bin "$build" --run-dir "$run" \
  --base-port "$base" --actor-args "--status-every 1" --replay-args "--snapshot-every-s 1000" \
  -- "${flags[@]}" --steps 100000000 --checkpoint-every 4000
log=$run/logs/actor-1.log
kill_actor_1() { kill -KILL "$(pgrep -f -- "es-actor .*--actor-id 1 .*--replay tcp://127.0.0.1:$base ")"; }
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
streams=$(grep -o "random stream [0-9]*" "$log" | cut -d' ' -f3 | sort -u | tr '\n' ' ')
[ "$(wc -w <<<"$streams")" = 2 ] || fail "the two starts of actor-1 drew from these random streams: $streams"
ok "its two starts drew their own random streams: $streams"

kill_actor_1
wait_until 20 "es-launch leaves the quickly failed actor-1 down" said "actor-1 failed [0-9]* s after its start"
sleep 1
[ "$(connections)" = 2 ] || fail "actor-1 was started a third time"
ok "killed again within 10 s of its start, actor-1 was left down: $(grep -o 'actor-1 failed.*' "$tmp/launch.log")"

updates() { csv_last "$run/train.csv" updates; }
before=$(updates)
kill -STOP "$(pgrep -f -- "es-replay .*--actor-bind tcp://127.0.0.1:$base ")"
sleep 1.5  # a status line of each actor after the replay's last ack
# The replay had stored at least what it acknowledged when it was killed.
counted=$(($(acked_transitions "$run/logs/actor-0.log") + $(acked_transitions "$run/logs/actor-1.log")))
kill -KILL "$(pgrep -f -- "es-replay .*--actor-bind tcp://127.0.0.1:$base ")"
[ ! -e "$run/replay.snap" ] || fail "es-replay wrote a snapshot before it was killed"
wait_until 20 "es-launch starts es-replay again" said "starting es-replay again (restart 1 of at most 1)"
wait_until 20 "the new es-replay restores its journal" grep -q "from the journal" "$run/logs/replay.log"
restored=$(grep -o '[0-9]* transitions ([0-9]* inserted) in all' "$run/logs/replay.log" | head -n 1 | cut -d' ' -f1)
held=$(held_of "$counted")
[ "${restored:-0}" -ge "$held" ] ||
  fail "es-replay restored ${restored:-no} transitions, fewer than the $held it held of the $counted it had acknowledged"
wait_until 60 "the learner trains on (500 updates past $before)" updates_reach "$run/train.csv" $((before + 500))
ok "es-replay, killed, was started again from its journal: $restored transitions (it had acknowledged" \
  "$counted), and the learner trained on: $before -> $(updates) updates"

# The newest checkpoint's fleet env step (empty before any).
checkpoint_step() { grep -o 'checkpoint written at [0-9]*' "$run/log.txt" | tail -n 1 | grep -o '[0-9]*$'; }
# train.csv is 1000 env steps past the newest checkpoint (so the learner has published past its updates).
well_past_checkpoint() {
  local at
  at=$(checkpoint_step)
  [ -n "$at" ] && [ "$(csv_last "$run/train.csv" env_steps)" -gt $((at + 1000)) ] 2>/dev/null
}
wait_until 60 "train.csv 1000 env steps past a checkpoint" well_past_checkpoint
kill -KILL "$(pgrep -f -- "es-learner .*--replay tcp://127.0.0.1:$((base + 1)) ")"
wait_until 20 "es-launch starts es-learner again" said "starting es-learner again (restart 1 of at most 1)"
wait_until 30 "the new es-learner resumes" grep -q "resumed from .* fleet env steps" "$run/log.txt"
wait_until 30 "actor-0 acts with the new learner's weights" \
  grep -q "weights from a restarted learner" "$run/logs/actor-0.log"
! grep -q "is older than" "$run/logs/actor-0.log" || fail "actor-0 refused the restarted learner's weights"
ok "es-learner, killed, was $(grep -o 'resumed from .* fleet env steps' "$run/log.txt"); actor-0 took" \
  "$(grep -o 'version [0-9]* (learner update [0-9]*) after version [0-9]*' "$run/logs/actor-0.log" | head -n 1)"

kill -TERM "${pid_of[launch]}"
finish launch 60
[ "$exit_status" = 130 ] || fail "es-launch exited with status $exit_status"
echo "PASS"
