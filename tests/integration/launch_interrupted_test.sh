#!/usr/bin/env bash
# (g) Ctrl-C on es-launch mid-run, as a terminal sends it (SIGINT to the whole process group), and later a closed
# terminal (SIGHUP to it): each time the actors hand over every env step they took, the learner checkpoints and
# the replay's snapshot holds all of it; es-launch -- --resume continues the run from there, at last to its end.
# Stopped while it starts its processes, it leaves none of them running.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

run=$tmp/run
base=$(free_base_port 3) || fail "no free ports for this scenario"
# A terminal's foreground es-launch takes SIGINT and SIGHUP; a script's shell (this one) may have either ignored.
# shellcheck disable=SC2016  # perl's own variables
launch=(perl -e '$SIG{INT} = $SIG{HUP} = "DEFAULT"; exec @ARGV or die "exec: $!\n"'
        bash "$src/deploy/es-launch" --actors 2 --bin "$build" --run-dir "$run" --base-port "$base"
        --learner-args "--fleet-every 1" --actor-args "--status-every 1" --)

# interrupt NAME SIGNAL RESTORED: signals es-launch's process group once the learner has 5 more train.csv rows,
# and checks that everything stopped and that the replay's snapshot holds the RESTORED transitions it started
# with plus every env step the actors took.
interrupt() {
  local name=$1 sig=$2 restored=$3 group=${pid_of[$1]} rows i line steps acked total=0
  rows=$(csv_rows "$run/train.csv")
  wait_until 90 "the learner trains (5 more train.csv rows)" rows_reach "$run/train.csv" $((rows + 5))
  kill "-$sig" -- "-$group"
  finish "$name" 60
  [ "$exit_status" = 130 ] || fail "es-launch exited with status $exit_status after SIG$sig, not the learner's 130"
  grep -q "interrupted; continue the run with" "$tmp/$name.log" || fail "es-launch did not say how to continue"
  [ -z "$(group_members "$group")" ] || fail "es-launch left processes running: $(group_members "$group")"
  ok "SIG$sig stopped every process; es-launch exited with the learner's status 130"

  stored=$(grep -o 'snapshot of [0-9]* transitions' "$run/logs/replay.log" | tail -n 1 | grep -o '[0-9]*')
  [ -n "$stored" ] || fail "the replay wrote no snapshot"
  for i in 0 1; do
    line=$(grep 'env steps' "$run/logs/actor-$i.log" | tail -n 1)
    steps=$(grep -o '[0-9]* env steps' <<<"$line" | grep -o '^[0-9]*')
    acked=$(grep -o '([0-9]* transitions)' <<<"$line" | grep -o '[0-9]*')
    { [ -n "$steps" ] && [ "$steps" = "$acked" ]; } ||
      fail "actor-$i took ${steps:-no} env steps and had ${acked:-no} transitions acknowledged: '$line'"
    total=$((total + steps))
  done
  [ "$stored" = $((restored + total)) ] ||
    fail "the replay's snapshot holds $stored transitions, not the $restored restored plus the actors' $total"
  ok "the snapshot holds the $restored transitions restored and all $total env steps the actors took"
}

# Stopped while it starts its processes, es-launch leaves none of them running.
for delay in 0 0.02 0.05 0.1; do
  spawn early "${launch[@]}" "${flags[@]}" --steps 100000000
  group=${pid_of[early]}
  sleep "$delay"
  kill -TERM "$group"
  finish early 60
  [ "$exit_status" != 124 ] || fail "es-launch stopped after $delay s did not exit within 60 s"
  [ -z "$(group_members "$group")" ] || fail "es-launch stopped after $delay s left processes running"
  rm -rf "$run"
done
ok "es-launch stopped 0-0.1 s after its start left no process running"

spawn launch "${launch[@]}" "${flags[@]}" --steps 100000000
interrupt launch INT 0
first=$stored
spawn resumed "${launch[@]}" --resume "$run"
wait_until 30 "the resumed replay restores its snapshot" grep -q "restored $first transitions" "$run/logs/replay.log"
interrupt resumed HUP "$first"

fleet_steps=$(csv_last "$run/fleet.csv" env_steps)
spawn finished "${launch[@]}" --resume "$run" --steps $((fleet_steps + 2000))
finish finished 120
[ "$exit_status" = 0 ] || fail "the resumed es-launch exited with status $exit_status"
grep -q "restored $stored transitions" "$run/logs/replay.log" || fail "the resumed replay did not restore $stored"
steps=$(csv_last "$run/fleet.csv" env_steps)
{ [ "${steps:-0}" -ge $((fleet_steps + 2000)) ] && [ "$steps" -le $((fleet_steps + 4000)) ]; } ||
  fail "the resumed run ended at ${steps:-no} fleet env steps, not $((fleet_steps + 2000)) or a little over"
# Each replay served with the run's settings (its config.toml), not the defaults: the flags' --buffer-size.
serving=$(grep -c "serving Hopper-v2 .* capacity $buffer_size," "$run/logs/replay.log")
[ "$serving" = 3 ] ||
  fail "$serving of 3 replays served with the run's settings: $(grep serving "$run/logs/replay.log")"
ok "es-launch -- --resume restored the $stored transitions and ran on from $fleet_steps to $steps fleet env steps"
echo "PASS"
