#!/usr/bin/env bash
# (j) A learner, then an actor, paused past the replay's heartbeat timeout (SIGSTOP for 13 s: a VM stalled, a
# laptop lid shut, a debugger attached). The replay closes each one's connection meanwhile; when the close comes as
# a reset, the replies waiting in the paused process's socket are lost with it (whether they are is up to timing:
# seams_test cuts connections deterministically). When the process goes on it reconnects, learns at its Hello
# what the replay still owes it, writes off the rest, and the run carries on.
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
lost=$(grep -o "was cut: [0-9]* sample requests" "$run/logs/learner.log" | grep -o '[0-9]*')
ok "after a 13 s pause (${lost:-no} replies lost) the learner trained on: $at -> $(steps) fleet env steps"

actor=$(process "actor/es-actor .*--actor-id 0 ")
acked=$(actor_acked "$run/logs/actor-0.log")
kill -STOP "$actor"
sleep 13
kill -CONT "$actor"
wait_until 30 "actor-0 has batches acked after its pause" acked_exceed "$run/logs/actor-0.log" $((acked + 50))
ok "after a 13 s pause actor-0 carried on: $acked -> $(actor_acked "$run/logs/actor-0.log") batches acked"
# Its status lines (one a second) are not made up for after the pause, as a burst.
burst=$(grep ' env steps, ' "$run/logs/actor-0.log" | cut -c2-20 | uniq -c | sort -rn | head -n 1)
[ "${burst%% 20*}" -le 3 ] || fail "actor-0 wrote a burst of status lines after its pause: $burst"

kill -TERM "${pid_of[launch]}"
finish launch 60
[ "$exit_status" = 130 ] || fail "es-launch exited with status $exit_status"
echo "PASS"
