#!/usr/bin/env bash
# (h) es-launch on a port another replay holds: its es-replay cannot bind, so es-launch stops the rest and exits
# with status 1 (not the stopped learner's 130, which would read as Ctrl-C), naming es-replay's error.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

base=$(free_base_port 3) || fail "no free ports for this scenario"
spawn holder "$replay_bin" "${flags[@]}" --actor-bind "tcp://127.0.0.1:$base" \
  --learner-bind "tcp://127.0.0.1:$((base + 1))"
wait_until 10 "the first replay serves" grep -q "serving" "$tmp/holder.log"

spawn launch bash "$src/deploy/es-launch" --actors 1 --bin "$build" --run-dir "$tmp/run" --base-port "$base" \
  -- "${flags[@]}" --steps 5000
group=${pid_of[launch]}
finish launch 60
[ "$exit_status" = 1 ] || fail "es-launch exited with status $exit_status, not 1"
grep -q "es-replay exited with status 1" "$tmp/launch.log" || fail "es-launch did not report es-replay's exit"
grep -q "cannot bind: Address already in use" "$tmp/launch.log" || fail "es-launch did not show es-replay's error"
grep -q "the run stopped because es-replay exited" "$tmp/launch.log" || fail "es-launch did not say why it stopped"
[ -z "$(group_members "$group")" ] || fail "es-launch left processes running: $(group_members "$group")"
alive holder || fail "the first replay died"
ok "es-launch exited with status 1: $(grep 'the run stopped' "$tmp/launch.log")"
echo "PASS"
