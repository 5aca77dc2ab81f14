#!/usr/bin/env bash
# (i) A run that es-launch is running, launched again by mistake (es-launch -- --resume DIR): the second launch is
# refused at once, naming the holder's pid, before it touches the run's logs; a second es-replay on its snapshot
# is refused too. The first run trains on untouched.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

run=$tmp/run
launch=(bash "$src/deploy/es-launch" --actors 1 --bin "$build")
spawn first "${launch[@]}" --run-dir "$run" -- "${flags[@]}" --steps 100000000
wait_until 90 "the first run trains (3 train.csv rows)" rows_reach "$run/train.csv" 3
sizes() { wc -c "$run"/logs/* | sort; }
before=$(sizes)

spawn second "${launch[@]}" -- --resume "$run"
finish second 30
[ "$exit_status" = 2 ] || fail "the second es-launch exited with status $exit_status, not 2"
grep -q "es-launch: error: $run is in use by another process (pid [0-9]*)" "$tmp/second.log" ||
  fail "the second es-launch did not name the run's holder: $(cat "$tmp/second.log")"
ok "the second es-launch was refused: $(cat "$tmp/second.log")"

base=$(free_base_port 2) || fail "no free ports for this scenario"
spawn replay "$replay_bin" "${flags[@]}" --run-dir "$run" --actor-bind "tcp://127.0.0.1:$base" \
  --learner-bind "tcp://127.0.0.1:$((base + 1))"
finish replay 10
[ "$exit_status" = 1 ] || fail "a second es-replay on the run exited with status $exit_status, not 1"
grep -q "es-replay: error: snapshot $run/replay.snap is in use by another process (pid [0-9]*)" "$tmp/replay.log" ||
  fail "the second es-replay did not name the snapshot's holder: $(cat "$tmp/replay.log")"
ok "a second es-replay on the run was refused: $(cat "$tmp/replay.log")"

rows=$(csv_rows "$run/train.csv")
wait_until 60 "the first run trains on (2 more train.csv rows)" rows_reach "$run/train.csv" $((rows + 2))
while read -r size file; do
  [ "$file" = total ] && continue
  now=$(wc -c <"$file")
  [ "$now" -ge "$size" ] || fail "$file shrank from $size to $now bytes"
done <<<"$before"
ok "the first run trains on ($rows -> $(csv_rows "$run/train.csv") rows), its logs untouched"
echo "PASS"
