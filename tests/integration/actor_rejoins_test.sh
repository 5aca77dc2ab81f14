#!/usr/bin/env bash
# (b) kill -9 one of two actors mid-run: the learner keeps training on the other's data; the killed actor,
# restarted under the same id, rejoins and acts with the current weights at once; stopped by SIGTERM, it hands
# over its last transitions.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

base=$(free_base_port 3) || fail "no free ports for this scenario"
actors=tcp://127.0.0.1:$base learners=tcp://127.0.0.1:$((base + 1)) weights=tcp://127.0.0.1:$((base + 2))
train=$tmp/run/train.csv
updates() { csv_last "$train" updates; }

spawn replay "$replay_bin" "${flags[@]}" --actor-bind "$actors" --learner-bind "$learners"
spawn learner "$learner_bin" "${flags[@]}" --steps 100000000 --run-dir "$tmp/run" --replay "$learners" \
  --weights-bind "$weights" --publish-every 10 --fleet-every 1
for i in 0 1; do
  spawn "actor-$i" "$actor_bin" "${flags[@]}" --actor-id "$i" --replay "$actors" --learner "$weights" --status-every 0.5
done
wait_until 90 "the learner trains (5 train.csv rows)" rows_reach "$train" 5
ok "the learner trains: $(updates) updates"

kill -KILL "${pid_of[actor-1]}"
finish actor-1 10
[ "$exit_status" = 137 ] || fail "actor-1 was not killed by SIGKILL (status $exit_status)"
killed_at=$(updates)
wait_until 60 "the learner keeps training without actor-1 (500 updates past $killed_at)" \
  updates_reach "$train" $((killed_at + 500))
alive learner || fail "the learner died with actor-1"
ok "the learner kept training without actor-1: $killed_at -> $(updates) updates"

restart_updates=$(updates)
start=$(date +%s%N)
spawn actor-1-again "$actor_bin" "${flags[@]}" --actor-id 1 --replay "$actors" --learner "$weights" --status-every 0.5
log=$tmp/actor-1-again.log
# Its first status line comes half a second after it starts acting; it must already act with weights newer than
# the learner's last train.csv row before the restart (versions are update counts + 1, published every 10 updates
# and train.csv rows every 50, so the learner had published that row's version + 1).
wait_until 30 "the restarted actor-1 reports a status line" grep -q 'policy version' "$log"
first=$(grep -o 'policy version [0-9]*' "$log" | head -n 1 | grep -o '[0-9]*$')
[ "$first" -gt "$restart_updates" ] ||
  fail "the restarted actor-1 first acted with version $first, older than the learner's $restart_updates updates"
wait_until 30 "the restarted actor-1 has batches acknowledged" acked_exceed "$log" 0
ok "actor-1 rejoined: it acted with version $first (the learner was at $restart_updates updates)" \
  "$((($(date +%s%N) - start) / 1000000)) ms after its start, and its batches are stored"
current=$(updates)
wait_until 30 "the restarted actor-1 keeps up with the learner" version_exceeds "$log" "$current"
ok "actor-1 follows the learner: version $(actor_version "$log") after $current updates"

# SIGTERM: the actor hands over its last transitions (the loop's unsent batch and what is packed) before it
# exits, so its final status line counts every env step it took as stored.
kill -TERM "${pid_of[actor-1-again]}"
finish actor-1-again 10
[ "$exit_status" = 0 ] || fail "actor-1 did not stop cleanly on SIGTERM (status $exit_status)"
last=$(grep 'env steps' "$log" | tail -n 1)
took=$(grep -o '[0-9]* env steps' <<<"$last" | grep -o '^[0-9]*')
stored=$(grep -o '([0-9]* transitions)' <<<"$last" | grep -o '[0-9]*')
[ -n "$took" ] && [ "$took" = "$stored" ] || fail "actor-1 stopped with $stored of its $took env steps stored: '$last'"
ok "actor-1 stopped on SIGTERM with all its $took env steps stored"

kill -TERM "${pid_of[learner]}"
finish learner 60
[ "$exit_status" = 130 ] || fail "the learner did not stop cleanly on SIGTERM (status $exit_status)"
[ -s "$tmp/run/checkpoints/latest.ckpt" ] || fail "the learner left no checkpoint"
ok "the learner stopped on SIGTERM with a checkpoint"
echo "PASS"
