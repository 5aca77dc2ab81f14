#!/usr/bin/env bash
# Learning benchmark (not a test): ES-TD3 (K=2, alpha=0.2) on Hopper-v2 for 300k env steps, 3 seeds, two at a
# time on a 2-core machine. Prints each seed's learning curve, best evaluation return and mean update time.
# Usage: bench/hopper_es_td3.sh [out-dir] [extra es-train flags...]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:-$root/runs/bench-hopper-es-td3-$(date +%Y%m%d-%H%M%S)}
shift || true
steps=${STEPS:-300000}
seeds=${SEEDS:-"0 1 2"}
jobs=${JOBS:-2}
[ -x "$root/build/learner/es-train" ] || bash "$root/deploy/build.sh"
mkdir -p "$out"
echo "benchmark: ES-TD3 K=2 alpha=0.2, Hopper-v2, $steps steps, seeds $seeds -> $out"
for s in $seeds; do
  echo "$s"
done | xargs -P "$jobs" -I{} "$root/build/learner/es-train" --env Hopper-v2 --algo td3 --critics 2 --es-alpha 0.2 \
  --steps "$steps" --seed {} --run-dir "$out/seed{}" "$@" >"$out/stdout.log" 2>&1 || true
python3 "$root/bench/summarize_runs.py" --threshold 2500 "$out"/seed*
