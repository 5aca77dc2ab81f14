#!/usr/bin/env bash
# (e) Kill es-learner (SIGKILL) as soon as a checkpoint is written, while the evaluation submitted at that step may
# still be running (60 HalfCheetah episodes of 1000 steps take a second or more): the checkpoint waits for it, so
# eval.csv already holds the row of the last evaluation at or before the checkpoint's step. A resumed learner starts
# its evaluations after that step, so a row missing there would be missing for good.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

base=$(free_base_port 3) || fail "no free ports for this scenario"
actors=tcp://127.0.0.1:$base learners=tcp://127.0.0.1:$((base + 1)) weights=tcp://127.0.0.1:$((base + 2))
run=$tmp/run
every=2000
# shellcheck disable=SC2054  # 32,32 is one value
slow_evals=(--env HalfCheetah-v2 --hidden 32,32 --batch-size 64 --buffer-size 50000 --start-steps 500
            --eval-every "$every" --eval-episodes 60 --log-every 50 --seed 3)

# The newest checkpoint's fleet env step past 0 (empty before any).
checkpoint_step() {
  grep -o 'checkpoint written at [0-9]*' "$run/log.txt" 2>/dev/null | grep -o '[0-9]*$' | awk '$1 > 0' | tail -n 1
}
checkpointed() { [ -n "$(checkpoint_step)" ]; }

spawn replay "$replay_bin" "${slow_evals[@]}" --actor-bind "$actors" --learner-bind "$learners"
spawn learner "$learner_bin" "${slow_evals[@]}" --steps 100000000 --run-dir "$run" --checkpoint-every "$every" \
  --replay "$learners" --weights-bind "$weights" --replay-timeout 1
spawn actor "$actor_bin" "${slow_evals[@]}" --actor-id 0 --replay "$actors" --learner "$weights" --replay-timeout 1
wait_until 120 "a checkpoint past step 0" checkpointed
kill -KILL "${pid_of[learner]}"
finish learner 30
at=$(checkpoint_step)
ok "es-learner killed right after its checkpoint at $at fleet env steps"

last_eval=$(awk -F, -v at="$at" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "env_steps") c = i; next }
                                 $c <= at { last = $c } END { print last }' "$run/eval.csv")
[ -n "$last_eval" ] && [ "$last_eval" -gt $((at - every)) ] ||
  fail "eval.csv's last row at or before the checkpoint's step $at is at '${last_eval}': an evaluation was lost"
ok "eval.csv holds the evaluation at $last_eval, within $every env steps of the checkpoint"
echo "PASS"
