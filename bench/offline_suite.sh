#!/usr/bin/env bash
# The offline benchmark (not a test; hours on 2 cores with the defaults, most of it CQL's): TD3+BC, ES-TD3+BC and
# CQL(TD3+BC) on Hopper-v2 datasets made here, as D4RL made its own. D4RL's files cannot be fetched on an offline
# machine; with one at hand, set DATASET=hopper-medium-v2.hdf5 and steps 1-2 are skipped.
#   1. the behaviour policy: SAC on Hopper-v2 for SOURCE_STEPS env steps (D4RL's medium policy is an early-stopped
#      SAC at about a third of expert), with --save-replay: its whole replay is the "replay" dataset (D4RL's
#      medium-replay recipe)
#   2. the "medium" dataset: es-collect, ROWS rows, with the SAC policy's actions sampled as D4RL's generation did
#   3. VARIANTS: TD3+BC (td3bc-es0), ES-TD3+BC (K = 2, td3bc-es0.2) and CQL(TD3+BC) (cql), or MCQ (mcq, not by
#      default: the slowest), on each of DATASETS, seeds SEEDS, STEPS gradient steps each, JOBS at a time (one
#      learner thread each)
#   4. per dataset, the table: D4RL normalized score as TD3+BC's paper reports it (the mean of the last 10
#      evaluations), with p-values, and the gradient-step rate
# Settings (environment): OUT (runs/offline-hopper), DATASET, DATASETS ("medium replay"), SOURCE_STEPS (100000),
# ROWS (1000000), STEPS (300000), SEEDS ("0 1 2"), JOBS (2), VARIANTS ("td3bc-es0 td3bc-es0.2 cql"). A rerun skips
# what is already done.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
[ -x "$root/build/learner/es-train" ] || bash "$root/deploy/build.sh"
bin=$root/build
out=${OUT:-$root/runs/offline-hopper}
source_steps=${SOURCE_STEPS:-100000}
rows=${ROWS:-1000000}
steps=${STEPS:-300000}
seeds=${SEEDS:-0 1 2}
jobs=${JOBS:-2}
variants=${VARIANTS:-td3bc-es0 td3bc-es0.2 cql}
mkdir -p "$out"

if [ -n "${DATASET:-}" ]; then
  names=given
else
  names=${DATASETS:-medium replay}
  if [ ! -f "$out/behaviour/checkpoints/policy.bin" ]; then
    echo "== 1. behaviour policy: SAC, $source_steps env steps, its replay kept"
    "$bin/learner/es-train" --env Hopper-v2 --algo sac --es-alpha 0 --steps "$source_steps" --seed 100 \
      --run-dir "$out/behaviour" --save-replay "$out/hopper-replay.hdf5"
  fi
  if [ ! -f "$out/hopper-replay.hdf5" ]; then  # a behaviour run from before --save-replay: its checkpoint has it
    "$bin/learner/es-train" --resume "$out/behaviour" --save-replay "$out/hopper-replay.hdf5"
  fi
  if [ ! -f "$out/hopper-medium.hdf5" ]; then
    echo "== 2. medium dataset: $rows rows"
    "$bin/tools/es-collect" --policy "$out/behaviour/checkpoints/policy.bin" --steps "$rows" --seed 100 \
      --out "$out/hopper-medium.hdf5"
  fi
fi
file_of() { [ "$1" = given ] && echo "$DATASET" || echo "$out/hopper-$1.hdf5"; }
# A variant is td3bc-esA (TD3+BC at ES α A), cql (CQL(TD3+BC)) or mcq (MCQ). The medium set's TD3+BC runs kept their first
# place (OUT/td3bc-esA) from when the suite had one dataset.
runs_of() { [ "$1" = medium ] && [ "${2#td3bc}" != "$2" ] && echo "$out/$2" || echo "$out/$1/$2"; }
flags_of() { case $1 in cql | mcq) echo "--algo $1" ;; *) echo "--algo td3bc --es-alpha ${1#td3bc-es}" ;; esac; }
label_of() {
  case $1 in cql) echo "CQL(TD3+BC)" ;; mcq) echo MCQ ;; td3bc-es0) echo "TD3+BC" ;; *) echo "ES-TD3+BC α=${1#td3bc-es}" ;; esac
}

echo "== 3. $variants on $names, seeds $seeds, $steps gradient steps"
for name in $names; do
  for seed in $seeds; do
    for variant in $variants; do
      dir=$(runs_of "$name" "$variant")/seed$seed
      [ -f "$dir/eval.csv" ] && [ "$(tail -1 "$dir/eval.csv" | cut -d, -f2)" = "$steps" ] && continue
      flags="--env Hopper-v2 $(flags_of "$variant") --dataset $(file_of "$name") --steps $steps --seed $seed"
      flags="$flags --threads 1"
      if [ -f "$dir/checkpoints/latest.ckpt" ]; then echo "$bin/learner/es-train --resume $dir $flags"
      else rm -rf "$dir"; echo "$bin/learner/es-train --run-dir $dir $flags"; fi
    done
  done
done | xargs -d '\n' -P "$jobs" -I{} sh -c '{} > /dev/null'

echo "== 4. D4RL normalized score (behaviour policy: $(tail -1 "$out/behaviour/eval.csv" 2>/dev/null |
  cut -d, -f4) return at its last evaluation)"
for name in $names; do
  groups=()
  for variant in $variants; do groups+=(--group "$(label_of "$variant")=$(runs_of "$name" "$variant")/seed*"); done
  echo; echo "## $name: $(file_of "$name")"; echo
  /usr/bin/python3 "$here/paper_table.py" --score normalized --metric last-10 "${groups[@]}"
  echo
  /usr/bin/python3 "$here/paper_table.py" --score normalized --metric best "${groups[@]}"
  echo
  echo "gradient steps per second (train.csv, median over windows and runs, 1 thread each, $jobs at a time):"
  for variant in $variants; do
    printf '  %s: ' "$(label_of "$variant")"
    cat "$(runs_of "$name" "$variant")"/seed*/train.csv | awk -F, '$1 == "0" { print $8 }' | sort -g |
      awk '{ v[NR] = $1 } END { printf "%.0f\n", NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
  done
done
