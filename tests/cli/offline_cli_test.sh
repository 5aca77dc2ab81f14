#!/usr/bin/env bash
# The offline path end to end, through the real binaries and real HDF5 files: es-collect records a dataset,
# es-train --dataset trains on it deterministically and resumes bit for bit, and bad input to either (or
# --dataset where it does not belong) ends with one clear error line.
set -u
train=$1 collect=$2 learner=$3
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

program=$collect
expect_error "give --policy FILE or --random-policy" --steps 10 --out "$tmp/x.hdf5"
expect_error "--random-policy needs --env" --random-policy --steps 10 --out "$tmp/x.hdf5"
expect_error "$tmp/none.bin" --policy "$tmp/none.bin" --steps 10 --out "$tmp/x.hdf5"
expect_error "unknown env 'Foo-v9'" --random-policy --env Foo-v9 --steps 10 --out "$tmp/x.hdf5"
expect_error "--steps must be positive" --random-policy --env Hopper-v2 --steps 0 --out "$tmp/x.hdf5"
expect_error "--expl-noise must be a finite number >= 0" --random-policy --env Hopper-v2 --steps 5 --expl-noise nan --out "$tmp/x.hdf5"
timeout 60 "$collect" --random-policy --env Hopper-v2 --steps 3000 --seed 1 --out "$tmp/random.hdf5" >"$tmp/collect.out" ||
  fail_check "es-collect --random-policy failed"
grep -q "3000 rows of Hopper-v2" "$tmp/collect.out" || fail_check "es-collect did not report its rows: $(cat "$tmp/collect.out")"
expect_error "never overwrites" --random-policy --env Hopper-v2 --steps 10 --out "$tmp/random.hdf5"

program=$train
expect_error "--algo td3bc learns offline: give it --dataset FILE" --algo td3bc --run-dir "$tmp/o1"
expect_error "--dataset $tmp/none.hdf5: no such file" --algo td3bc --dataset "$tmp/none.hdf5" --run-dir "$tmp/o2"
expect_error "key 'observations' has 11 columns, the env needs 17" --env Walker2d-v2 --algo td3bc \
  --dataset "$tmp/random.hdf5" --run-dir "$tmp/o3"
# HalfCheetah and Walker2d have the same shapes: the task es-collect wrote into the file tells them apart.
timeout 60 "$collect" --random-policy --env HalfCheetah-v2 --steps 300 --out "$tmp/cheetah.hdf5" >/dev/null ||
  fail_check "es-collect on HalfCheetah failed"
expect_error "was recorded in HalfCheetah-v2, not in --env Walker2d-v2" --env Walker2d-v2 --algo td3bc \
  --dataset "$tmp/cheetah.hdf5" --run-dir "$tmp/o3b"
expect_error "--bc-alpha does not apply to redq" --algo redq --bc-alpha 1 --dataset "$tmp/random.hdf5" \
  --run-dir "$tmp/o4"
echo "not hdf5" >"$tmp/text.hdf5"
expect_error "is not an HDF5 file" --algo td3bc --dataset "$tmp/text.hdf5" --run-dir "$tmp/o5"
program=$learner
expect_error "--dataset: es-learner learns from actors" --algo td3bc --dataset "$tmp/random.hdf5" --run-dir "$tmp/o6"

# Same seed, same files; stopped at 600 and resumed to 1200, the same files again (wall-time columns aside).
offline=(--env Hopper-v2 --algo td3bc --dataset "$tmp/random.hdf5" --eval-every 400 --eval-episodes 2 --log-every 200
         --checkpoint-every 600 --batch-size 64 --hidden 32,32 --seed 3 --threads 1)
timeout 120 "$train" "${offline[@]}" --steps 1200 --run-dir "$tmp/a" >/dev/null 2>&1 || fail_check "offline run a failed"
timeout 120 "$train" "${offline[@]}" --steps 1200 --run-dir "$tmp/b" >/dev/null 2>&1 || fail_check "offline run b failed"
timeout 120 "$train" "${offline[@]}" --steps 600 --run-dir "$tmp/c" >/dev/null 2>&1 || fail_check "offline run c failed"
timeout 120 "$train" --resume "$tmp/c" --steps 1200 >/dev/null 2>&1 || fail_check "offline resume of c failed"
# Columns that measure time: wall_s in both files, updates_per_s, env_steps_per_s and update_ms in train.csv.
strip() { cut -d, -f"$2" "$1"; }
for run in b c; do
  cmp -s <(strip "$tmp/a/eval.csv" 1,2,4-) <(strip "$tmp/$run/eval.csv" 1,2,4-) ||
    fail_check "eval.csv of run $run differs from run a's"
  cmp -s <(strip "$tmp/a/train.csv" 1,2,4-7) <(strip "$tmp/$run/train.csv" 1,2,4-7) ||
    fail_check "train.csv of run $run differs from run a's"
done
[ "$(head -1 "$tmp/a/eval.csv")" = "env_steps,updates,wall_s,return_mean,return_std,length_mean,normalized_score" ] ||
  fail_check "eval.csv header: $(head -1 "$tmp/a/eval.csv")"
[ "$(wc -l <"$tmp/a/eval.csv")" -eq 5 ] || fail_check "eval.csv of a 1200-step run at --eval-every 400 has $(wc -l <"$tmp/a/eval.csv") lines"
awk -F, 'NR > 1 { want = 100 * ($4 + 20.272305) / (3234.3 + 20.272305); if ((want - $7)^2 > 1e-6) bad = 1 }
         END { exit bad }' "$tmp/a/eval.csv" || fail_check "normalized_score is not D4RL's Hopper normalization"

# SAC+BC trains on the same file (states normalized too: its policy.bin carries the map).
timeout 120 "$train" "${offline[@]/td3bc/sacbc}" --steps 400 --run-dir "$tmp/sacbc" >/dev/null 2>&1 || fail_check "sacbc run failed"
[ "$(wc -l <"$tmp/sacbc/eval.csv")" -eq 3 ] || fail_check "sacbc's eval.csv: $(cat "$tmp/sacbc/eval.csv")"
# CQL(TD3+BC): TD3+BC (ES off) whose critics carry CQL's penalty, weight 5; it is in their loss, which so differs.
timeout 120 "$train" "${offline[@]/td3bc/cql}" --steps 400 --run-dir "$tmp/cql" >/dev/null 2>&1 ||
  fail_check "cql run failed"
grep -q "with cql (K=2, es-alpha=0, bc-alpha=2.5, cql-weight=5, mcq-lambda=1)" "$tmp/cql/log.txt" || fail_check "cql's defaults: $(grep training "$tmp/cql/log.txt")"
[ "$(wc -l <"$tmp/cql/eval.csv")" -eq 3 ] || fail_check "cql's eval.csv: $(cat "$tmp/cql/eval.csv")"
timeout 120 "$train" "${offline[@]}" --es-alpha 0 --steps 400 --run-dir "$tmp/td3bc0" >/dev/null 2>&1 ||
  fail_check "td3bc (es-alpha 0) run failed"
cmp -s <(cut -d, -f4 "$tmp/cql/train.csv") <(cut -d, -f4 "$tmp/td3bc0/train.csv") &&
  fail_check "cql's critic losses are td3bc's: no penalty"
# MCQ: SAC whose critics also regress the policy's actions to a behaviour model's best value; raw states, as its
# reference trains on.
timeout 120 "$train" "${offline[@]/td3bc/mcq}" --vae-hidden 32,32 --steps 400 --run-dir "$tmp/mcq" >/dev/null 2>&1 ||
  fail_check "mcq run failed"
grep -q "with mcq (K=2, es-alpha=0, bc-alpha=0, cql-weight=0, mcq-lambda=0.7)" "$tmp/mcq/log.txt" ||
  fail_check "mcq's defaults: $(grep training "$tmp/mcq/log.txt")"
grep -q "states normalized" "$tmp/mcq/log.txt" && fail_check "mcq normalized the states"
[ "$(wc -l <"$tmp/mcq/eval.csv")" -eq 3 ] || fail_check "mcq's eval.csv: $(cat "$tmp/mcq/eval.csv")"
timeout 120 "$train" --resume "$tmp/mcq" --steps 600 >/dev/null 2>&1 || fail_check "mcq's resume failed"
program=$train
expect_error "--mcq-lambda applies to mcq and sacbc" --algo td3bc --mcq-lambda 0.5 --dataset "$tmp/random.hdf5" \
  --run-dir "$tmp/o12"
expect_error "two regularizers: give one" --algo mcq --cql-weight 5 --dataset "$tmp/random.hdf5" --run-dir "$tmp/o13"
expect_error "--mcq-lambda must be in (0, 1]" --algo mcq --mcq-lambda 0 --dataset "$tmp/random.hdf5" --run-dir "$tmp/o14"
expect_error "--cql-weight is an offline regularizer" --algo td3 --cql-weight 5 --run-dir "$tmp/o10"
expect_error "--cql-weight must be a finite number >= 0" --algo cql --cql-weight nan --dataset "$tmp/random.hdf5" \
  --run-dir "$tmp/o11"

# An online run's replay, written as a D4RL file (D4RL's *-replay sets), trains offline as any dataset does.
timeout 120 "$train" --steps 1500 --start-steps 500 --hidden 32,32 --batch-size 64 --eval-every 500 --eval-episodes 1 \
  --threads 1 --run-dir "$tmp/online" --save-replay "$tmp/replay.hdf5" >/dev/null 2>&1 || fail_check "--save-replay run failed"
grep -q "replay written to $tmp/replay.hdf5: 1500 rows" "$tmp/online/log.txt" || fail_check "the replay was not written whole"
timeout 120 "$train" "${offline[@]/$tmp\/random.hdf5/$tmp/replay.hdf5}" --steps 400 --run-dir "$tmp/on-replay" >/dev/null 2>&1 ||
  fail_check "training on a saved replay failed"
program=$train
expect_error "--save-replay $tmp/replay.hdf5 exists" --steps 10 --run-dir "$tmp/o7" --save-replay "$tmp/replay.hdf5"
expect_error "--save-replay: only es-train's online runs" --algo td3bc --dataset "$tmp/random.hdf5" --run-dir "$tmp/o8" \
  --save-replay "$tmp/r2.hdf5"
program=$learner
expect_error "--save-replay: only es-train's online runs" --run-dir "$tmp/o9" --save-replay "$tmp/r3.hdf5"
program=$train

# A resume that finds another dataset under the same path is refused, naming both sizes.
timeout 60 "$collect" --random-policy --env Hopper-v2 --steps 2000 --seed 2 --out "$tmp/other.hdf5" >/dev/null
mv "$tmp/other.hdf5" "$tmp/random.hdf5"
program=$train
expect_error "trained on another dataset" --resume "$tmp/c" --steps 1800

# The trained policy (its state normalization inside policy.bin) acts in es-collect.
timeout 60 "$collect" --policy "$tmp/a/checkpoints/policy.bin" --steps 500 --out "$tmp/from-policy.hdf5" >"$tmp/p.out" ||
  fail_check "es-collect could not act with an offline run's policy.bin"
program=$collect
expect_error "acts in Hopper-v2, not in --env Walker2d-v2" --policy "$tmp/a/checkpoints/policy.bin" --env Walker2d-v2 \
  --steps 10 --out "$tmp/y.hdf5"
finish_checks offline
