#!/usr/bin/env bash
# (j) A learner, then an actor, paused past the replay's heartbeat timeout (SIGSTOP for 13 s: a VM stalled, a
# laptop lid shut, a debugger attached). The replay closes each one's connection meanwhile, and the replies it
# sends then are lost; when the process goes on it reconnects, learns at its Hello what the replay still owes it,
# writes off the rest, and the run carries on.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

run=$tmp/run
base=$(free_base_port 3) || fail "no free ports for this scenario"
spawn launch bash "$src/deploy/es-launch" --actors 2 --bin "$build" --run-dir "$run" --base-port "$base" \
  --learner-args "--fleet-every 1" --actor-args "--status-every 1" -- "${flags[@]}" --steps 100000000
wait_until 60 "the learner updates" updates_reach "$run/train.csv" 1000

process() { pgrep -f -- "$1" | head -n 1; }
steps() { csv_last "$run/fleet.csv" env_steps; }
steps_exceed() { [ "$(steps)" -gt "$1" ] 2>/dev/null; }

learner=$(process "learner/es-learner .*--run-dir $run")
kill -STOP "$learner"
sleep 13
kill -CONT "$learner"
at=$(steps)
wait_until 30 "the fleet trains on after the learner's pause" steps_exceed $((at + 2000))
grep -q "was cut: [0-9]* sample requests went unanswered; asking again" "$run/logs/learner.log" ||
  fail "the learner did not say its connection was cut"
ok "after a 13 s pause the learner asked again for what it had lost, and the fleet went on: $at -> $(steps) env steps"

actor=$(process "actor/es-actor .*--actor-id 0 ")
acked=$(actor_acked "$run/logs/actor-0.log")
kill -STOP "$actor"
sleep 13
kill -CONT "$actor"
wait_until 30 "actor-0 has batches acked after its pause" acked_exceed "$run/logs/actor-0.log" $((acked + 50))
ok "after a 13 s pause actor-0 carried on: $acked -> $(actor_acked "$run/logs/actor-0.log") batches acked"

kill -TERM "${pid_of[launch]}"
finish launch 60
[ "$exit_status" = 130 ] || fail "es-launch exited with status $exit_status"
echo "PASS"
