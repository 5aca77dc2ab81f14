#!/usr/bin/env bash
# (g) Ctrl-C on es-launch mid-run, as a terminal sends it (SIGINT to the whole process group): the actors hand over
# every env step they took, the learner checkpoints and the replay's snapshot holds all of it; es-launch -- --resume
# then continues the run from there to its end.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

run=$tmp/run
base=$(free_base_port 3) || fail "no free ports for this scenario"
launch=(bash "$src/deploy/es-launch" --actors 2 --bin "$build" --run-dir "$run" --base-port "$base"
        --learner-args "--fleet-every 1" --actor-args "--status-every 1")
# A script's shell starts its background jobs with SIGINT ignored; a terminal's foreground es-launch takes it.
# shellcheck disable=SC2016  # perl's own variables
spawn launch perl -e '$SIG{INT} = "DEFAULT"; exec @ARGV or die "exec: $!\n"' "${launch[@]}" -- "${flags[@]}" \
  --steps 100000000
group=${pid_of[launch]}
wait_until 90 "the learner trains (5 train.csv rows)" rows_reach "$run/train.csv" 5
kill -INT -- "-$group"
finish launch 60
[ "$exit_status" = 130 ] || fail "es-launch exited with status $exit_status after Ctrl-C, not the learner's 130"
grep -q "interrupted; continue the run with" "$tmp/launch.log" || fail "es-launch did not say how to continue"
[ -z "$(group_members "$group")" ] || fail "es-launch left processes running: $(group_members "$group")"
ok "Ctrl-C stopped every process; es-launch exited with the learner's status 130"

stored=$(grep -o 'snapshot of [0-9]* transitions' "$run/logs/replay.log" | grep -o '[0-9]*')
[ -n "$stored" ] || fail "the replay wrote no snapshot"
total=0
for i in 0 1; do
  line=$(grep 'env steps' "$run/logs/actor-$i.log" | tail -n 1)
  steps=$(grep -o '[0-9]* env steps' <<<"$line" | grep -o '^[0-9]*')
  acked=$(grep -o '([0-9]* transitions)' <<<"$line" | grep -o '[0-9]*')
  { [ -n "$steps" ] && [ "$steps" = "$acked" ]; } ||
    fail "actor-$i took ${steps:-no} env steps and had ${acked:-no} transitions acknowledged: '$line'"
  total=$((total + steps))
done
[ "$stored" = "$total" ] || fail "the replay's snapshot holds $stored transitions, the actors took $total env steps"
ok "the snapshot holds all $stored env steps the actors took"

fleet_steps=$(csv_last "$run/fleet.csv" env_steps)
spawn resumed "${launch[@]}" -- --resume "$run" --steps $((fleet_steps + 2000))
finish resumed 120
[ "$exit_status" = 0 ] || fail "the resumed es-launch exited with status $exit_status"
grep -q "restored $stored transitions" "$run/logs/replay.log" || fail "the resumed replay did not restore $stored"
steps=$(csv_last "$run/fleet.csv" env_steps)
[ "${steps:-0}" -ge $((fleet_steps + 2000)) ] || fail "the resumed run ended at ${steps:-no} fleet env steps"
ok "es-launch -- --resume restored the $stored transitions and ran on from $fleet_steps to $steps fleet env steps"
echo "PASS"
