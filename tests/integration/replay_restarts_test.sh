#!/usr/bin/env bash
# (c) Stop es-replay mid-run (SIGTERM: it writes its snapshot) and start it again with --restore: it holds the
# transitions it had at the snapshot, and the learner and the actors, which outlive it, resume with it — the
# learner's updates keep increasing after the restart.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

base=$(free_base_port 3) || fail "no free ports for this scenario"
actors=tcp://127.0.0.1:$base learners=tcp://127.0.0.1:$((base + 1)) weights=tcp://127.0.0.1:$((base + 2))
train=$tmp/run/train.csv
updates() { csv_last "$train" updates; }
replay_flags=("${flags[@]}" --actor-bind "$actors" --learner-bind "$learners" --snapshot-path "$tmp/replay.snap"
              --snapshot-every-s 0)

spawn replay "$replay_bin" "${replay_flags[@]}"
spawn learner "$learner_bin" "${flags[@]}" --steps 100000000 --run-dir "$tmp/run" --replay "$learners" \
  --weights-bind "$weights" --replay-timeout 1 --fleet-every 1
for i in 0 1; do
  spawn "actor-$i" "$actor_bin" "${flags[@]}" --actor-id "$i" --replay "$actors" --learner "$weights" \
    --replay-timeout 1 --status-every 0.5
done
wait_until 90 "the learner trains (5 train.csv rows)" rows_reach "$train" 5
ok "the learner trains: $(updates) updates"

kill -TERM "${pid_of[replay]}"
finish replay 60
[ "$exit_status" = 0 ] || fail "es-replay exited with status $exit_status on SIGTERM"
snapshot=$(grep -o 'snapshot of [0-9]* transitions' "$tmp/replay.log" | tail -n 1 | grep -o '[0-9]\+')
[ "${snapshot:-0}" -gt 0 ] || fail "es-replay wrote no snapshot"
ok "es-replay stopped with a snapshot of $snapshot transitions"

sleep 3  # longer than the learner's and the actors' --replay-timeout: they find the replay gone
for p in learner actor-0 actor-1; do alive "$p" || fail "$p died without the replay"; done
before=$(updates)
spawn replay-again "$replay_bin" "${replay_flags[@]}" --restore
wait_until 30 "es-replay restores its snapshot" grep -q 'restored [0-9]* transitions' "$tmp/replay-again.log"
restored=$(grep -o 'restored [0-9]* transitions' "$tmp/replay-again.log" | grep -o '[0-9]\+')
[ "$restored" = "$snapshot" ] || fail "es-replay restored $restored transitions, its snapshot held $snapshot"
ok "es-replay restored the $restored transitions of its snapshot"

wait_until 60 "the learner resumes sampling (200 updates past $before)" updates_reach "$train" $((before + 200))
grep -q 'restarted; a new session begins' "$tmp/learner.log" || fail "the learner did not see the replay restart"
ok "the learner resumed sampling: $before -> $(updates) updates"
for i in 0 1; do
  grep -q 'restarted; a new session begins' "$tmp/actor-$i.log" || fail "actor-$i did not see the replay restart"
  wait_until 30 "actor-$i's batches are stored by the new replay" \
    acked_exceed "$tmp/actor-$i.log" "$(actor_acked "$tmp/actor-$i.log")"
done
ok "both actors carry on with the new replay"

for p in actor-0 actor-1 replay-again learner; do kill -TERM "${pid_of[$p]}"; done
finish learner 60
[ "$exit_status" = 130 ] || fail "the learner did not stop cleanly on SIGTERM (status $exit_status)"
echo "PASS"
