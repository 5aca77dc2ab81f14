#!/usr/bin/env bash
# (a) A whole run through es-launch on loopback: es-replay, es-learner and 2 es-actors train briefly; transitions
# from every actor arrive, the learner updates, the actors' policy versions advance, and es-launch stops every
# process and exits with the learner's status. At the end the replay tells the actors the run is finished: they
# stop by themselves with every batch stored, so the final snapshot holds every env step they took.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

run=$tmp/run
base=$(free_base_port 3) || fail "no free ports for this scenario"
spawn launch bash "$src/deploy/es-launch" --actors 2 --bin "$build" --run-dir "$run" --base-port "$base" \
  --learner-args "--fleet-every 1 --publish-every 20" --actor-args "--status-every 1" -- "${flags[@]}" --steps 5000
group=${pid_of[launch]}
finish launch 150
[ "$exit_status" = 0 ] || fail "es-launch exited with status $exit_status"
ok "es-launch exited with the learner's status 0"
[ -z "$(group_members "$group")" ] || fail "es-launch left processes running: $(group_members "$group")"

for f in config.toml log.txt train.csv eval.csv fleet.csv checkpoints/latest.ckpt replay.snap logs/learner.log \
  logs/replay.log logs/actor-0.log logs/actor-1.log; do
  [ -s "$run/$f" ] || fail "the run directory lacks $f"
done
ok "the run directory holds every file"

rows=$(csv_rows "$run/train.csv")
updates=$(csv_last "$run/train.csv" updates)
{ [ "$rows" -ge 10 ] && [ "${updates:-0}" -ge 1000 ]; } || fail "train.csv has $rows rows, last at ${updates:-no} updates"
ok "the learner updated: $rows train.csv rows, $updates updates"
[ "$(csv_rows "$run/eval.csv")" -ge 2 ] || fail "eval.csv has fewer than 2 evaluations"
steps=$(csv_last "$run/fleet.csv" env_steps)
[ "${steps:-0}" -ge 5000 ] || fail "fleet.csv ends at ${steps:-no} env steps, not 5000"
awk -F, 'NR > 1 && $4 == 2 { found = 1 } END { exit !found }' "$run/fleet.csv" ||
  fail "fleet.csv never saw 2 actors connected"
ok "fleet.csv saw both actors and $steps env steps"

taken=0
for i in 0 1; do
  # What the replay reported of this actor to the learner, last: transitions stored and the policy version used.
  line=$(grep "actor-$i: " "$run/log.txt" | tail -n 1)
  stored=$(grep -o '[0-9]* transitions stored' <<<"$line" | grep -o '^[0-9]*')
  version=$(grep -o 'policy version [0-9]*' <<<"$line" | grep -o '[0-9]*$')
  [ "${stored:-0}" -gt 0 ] || fail "the replay stored no transitions from actor-$i: '$line'"
  [ "${version:-0}" -gt 1 ] || fail "actor-$i never acted with trained weights: '$line'"
  acked=$(actor_acked "$run/logs/actor-$i.log")
  [ "$acked" -gt 0 ] || fail "actor-$i had no batch acknowledged"
  ok "actor-$i: $stored transitions stored, $acked batches acked, last acting with weights version $version"
  grep -q "stopped: the run is finished" "$run/logs/actor-$i.log" || fail "actor-$i was not told the run finished"
  last=$(grep ' env steps, ' "$run/logs/actor-$i.log" | tail -n 1)
  grep -q ' 0 dropped, 0 unconfirmed' <<<"$last" || fail "actor-$i left batches unstored: '$last'"
  taken=$((taken + $(sed -E 's/.*\] ([0-9]+) env steps, .*/\1/' <<<"$last")))
done
ok "both actors stopped at the end of the run with every batch acknowledged"
snapped=$(grep -o 'snapshot of [0-9]* transitions' "$run/logs/replay.log" | tail -n 1 | grep -o '[0-9]*')
[ "${snapped:-0}" = "$taken" ] || fail "the final snapshot holds ${snapped:-no} transitions; the actors took $taken"
ok "the final snapshot holds all $taken env steps the actors took"
echo "PASS"
