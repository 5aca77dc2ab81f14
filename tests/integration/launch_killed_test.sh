#!/usr/bin/env bash
# (m) es-launch itself is killed (kill -9) mid-run: its es-replay, es-learner and es-actors do not run on as
# orphans. Each is sent SIGTERM by the kernel and stops as on Ctrl-C: the learner checkpoints, the replay's last
# snapshot holds every transition it acknowledged; and es-launch -- --resume continues the run from there.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

run=$tmp/run
base=$(free_base_port 3) || fail "no free ports for this scenario"
launch=(bash "$src/deploy/es-launch" --actors 2 --bin "$build" --run-dir "$run" --base-port "$base"
        --actor-args "--status-every 1" --)
spawn launch "${launch[@]}" "${flags[@]}" --steps 100000000
group=${pid_of[launch]}
wait_until 90 "the learner trains (5 train.csv rows)" rows_reach "$run/train.csv" 5
kill -KILL "$group"
{ finish launch 10; } 2>/dev/null  # not bash's "Killed" line
[ "$exit_status" = 137 ] || fail "es-launch, sent SIGKILL, exited with status $exit_status"

ended() { [ -z "$(group_members "$group")" ]; }
wait_until 60 "every process of the killed es-launch ends" ended
ok "killed, es-launch left no process running"

grep -q "stopping" "$run/logs/replay.log" || fail "es-replay did not stop as on SIGTERM"
stored=$(grep -o 'snapshot of [0-9]* transitions' "$run/logs/replay.log" | tail -n 1 | grep -o '[0-9]*')
[ -n "$stored" ] || fail "es-replay wrote no snapshot as it stopped"
acked_total=$(($(acked_transitions "$run/logs/actor-0.log") + $(acked_transitions "$run/logs/actor-1.log")))
held=$(held_of "$acked_total")
[ "$stored" -ge "$held" ] ||
  fail "the replay's snapshot holds $stored transitions, fewer than the $held it held of the $acked_total acknowledged"
checkpoint=$(grep -o 'checkpoint written at [0-9]*' "$run/log.txt" | tail -n 1)
[ -n "$checkpoint" ] || fail "es-learner wrote no checkpoint as it stopped"
ok "each stopped as on SIGTERM: a snapshot of $stored transitions (the actors had $acked_total acknowledged), $checkpoint"

rows=$(csv_rows "$run/train.csv")
spawn resumed bash "$src/deploy/es-launch" --actors 1 --bin "$build" --base-port "$base" -- --resume "$run"
wait_until 90 "the resumed run trains (2 more train.csv rows)" rows_reach "$run/train.csv" $((rows + 2))
grep -q "restored $stored transitions" "$run/logs/replay.log" ||
  fail "the resumed es-replay did not restore the $stored transitions: $(grep restored "$run/logs/replay.log")"
kill -TERM "${pid_of[resumed]}"
finish resumed 60
[ "$exit_status" = 130 ] || fail "the resumed es-launch exited with status $exit_status"
ok "es-launch -- --resume continued the run from its $stored transitions"
