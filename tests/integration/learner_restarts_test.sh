#!/usr/bin/env bash
# (d) Kill es-learner (SIGKILL: no last checkpoint) some rows after a checkpoint, and start it again with --resume
# while the replay and the actors carry on: it continues from the checkpoint, its metrics files first drop the
# rows the dead learner wrote past it (env_steps never steps back down a file), it trains on, and the actors act
# with its weights. Then a resume that diverges stops (status 3) without writing its checkpoint.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

base=$(free_base_port 3) || fail "no free ports for this scenario"
actors=tcp://127.0.0.1:$base learners=tcp://127.0.0.1:$((base + 1)) weights=tcp://127.0.0.1:$((base + 2))
run=$tmp/run
train=$run/train.csv
updates() { csv_last "$train" updates; }
learner_flags=(--replay "$learners" --weights-bind "$weights" --replay-timeout 1 --fleet-every 0.5)

# The newest checkpoint's fleet env step (empty before any).
checkpoint_step() {
  grep -o 'checkpoint written at [0-9]*' "$run/log.txt" 2>/dev/null | tail -n 1 | grep -o '[0-9]*$'
}
# train.csv has a row past the newest checkpoint.
rows_past_checkpoint() {
  local at
  at=$(checkpoint_step)
  [ -n "$at" ] && [ "$(csv_last "$train" env_steps)" -gt "$at" ] 2>/dev/null
}
# FILE: env_steps never decreases from one row to the next.
monotone() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "env_steps") c = i; next }
           $c < last { print FILENAME ": env_steps " $c " after " last; bad = 1 } { last = $c } END { exit bad }' "$1"
}

spawn replay "$replay_bin" "${flags[@]}" --actor-bind "$actors" --learner-bind "$learners"
spawn learner "$learner_bin" "${flags[@]}" --steps 100000000 --run-dir "$run" --checkpoint-every 1500 \
  "${learner_flags[@]}"
for i in 0 1; do
  spawn "actor-$i" "$actor_bin" "${flags[@]}" --actor-id "$i" --replay "$actors" --learner "$weights" \
    --replay-timeout 1 --status-every 0.5
done
# The actors paused, the fleet's env steps stand still, so no checkpoint can come between the check and the kill.
for _ in $(seq 20); do
  wait_until 120 "a checkpoint with train.csv rows past it" rows_past_checkpoint
  for i in 0 1; do kill -STOP "${pid_of[actor-$i]}"; done
  sleep 0.5
  rows_past_checkpoint && break
  for i in 0 1; do kill -CONT "${pid_of[actor-$i]}"; done
done
kill -KILL "${pid_of[learner]}"
finish learner 30
for i in 0 1; do kill -CONT "${pid_of[actor-$i]}"; done
at=$(checkpoint_step)
ok "es-learner killed with train.csv at $(csv_last "$train" env_steps) env steps, its checkpoint at $at"

# A --resume its checkpoint refuses (another env) leaves the run as it was: config.toml, and the rows past the
# checkpoint, which the real resume below drops.
cp "$run/config.toml" "$tmp/config.before"
spawn refused "$learner_bin" --resume "$run" "${learner_flags[@]}" --env Walker2d-v2
finish refused 30
[ "$exit_status" = 1 ] || fail "es-learner resuming a Hopper run as Walker2d-v2 exited with status $exit_status"
grep -q "checkpoint is td3 on Hopper-v2, this run is td3 on Walker2d-v2" "$tmp/refused.log" ||
  fail "the refused resume did not name both envs: $(tail -n 1 "$tmp/refused.log")"
cmp -s "$run/config.toml" "$tmp/config.before" || fail "a refused --resume rewrote the run's config.toml"
ok "a resume as Walker2d-v2 was refused and left config.toml as it was"

before=$(updates)
spawn learner-again "$learner_bin" --resume "$run" "${learner_flags[@]}"
wait_until 60 "the resumed learner starts" grep -q 'resumed from' "$run/log.txt"
grep -q "dropped [0-9]* rows .* past the checkpoint's fleet step $at" "$run/log.txt" ||
  fail "the resumed learner dropped no rows past its checkpoint at $at"
ok "$(grep -o 'dropped [0-9]* rows' "$run/log.txt")"
wait_until 60 "the resumed learner trains (100 updates past $before)" updates_reach "$train" $((before + 100))
for f in train.csv eval.csv fleet.csv; do
  monotone "$run/$f" || fail "$f steps back after the resume"
done
ok "train.csv, eval.csv and fleet.csv keep their env_steps in order: $before -> $(updates) updates"
# Its weights are numbered from the checkpoint's updates again, below those the dead learner published last: the
# actors act with them all the same.
for i in 0 1; do
  wait_until 20 "actor-$i acts with the resumed learner's weights" \
    grep -q "weights from a restarted learner" "$tmp/actor-$i.log"
  ! grep -q "is older than" "$tmp/actor-$i.log" || fail "actor-$i refused the resumed learner's weights"
done
ok "actor-0 $(grep -o 'weights from a restarted learner: .*' "$tmp/actor-0.log" | head -n 1)"

kill -TERM "${pid_of[learner-again]}"
finish learner-again 60
[ "$exit_status" = 130 ] || fail "the resumed learner did not stop cleanly on SIGTERM (status $exit_status)"

# A resume whose training diverges (learning rates far too high) stops with the reason, in its log too, and writes
# no checkpoint, so the last finite one stays to resume from; the replay and the actors carry on.
cp "$run/checkpoints/latest.ckpt" "$tmp/ckpt.before"
spawn diverged "$learner_bin" --resume "$run" "${learner_flags[@]}" --critic-lr 10000 --actor-lr 10000
finish diverged 60
[ "$exit_status" = 3 ] || fail "the diverging learner exited with status $exit_status"
grep -q "es-learner: error: training diverged at update [0-9]*: " "$tmp/diverged.log" ||
  fail "the diverging learner did not say it diverged: $(tail -n 1 "$tmp/diverged.log")"
grep -q "\[error\] training diverged at update" "$run/log.txt" || fail "log.txt does not say why the learner ended"
cmp -s "$run/checkpoints/latest.ckpt" "$tmp/ckpt.before" || fail "the diverging learner wrote a checkpoint"
for p in actor-0 actor-1 replay; do alive "$p" || fail "$p ended with the diverging learner"; done
ok "$(grep -o 'training diverged at update [0-9]*: [a-z_ 0-9]* is [-a-z]*' "$tmp/diverged.log")"

for p in actor-0 actor-1 replay; do kill -TERM "${pid_of[$p]}"; done
echo "PASS"
