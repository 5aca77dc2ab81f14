#!/usr/bin/env bash
# A learning benchmark (not a test): trains one configuration on several seeds, two at a time on a 2-core
# machine, then prints each seed's learning curve, best and final evaluation returns and mean update time.
# Usage: bench/learning.sh NAME THRESHOLD -- <es-train flags (without --seed/--run-dir)>
#   SEEDS="0 1 2" JOBS=2 OUT=runs/bench-NAME-... override the defaults.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
name=$1 threshold=$2
shift 2
[ "${1:-}" = "--" ] && shift
seeds=${SEEDS:-"0 1 2"}
jobs=${JOBS:-2}
out=${OUT:-$root/runs/bench-$name-$(date +%Y%m%d-%H%M%S)}
[ -x "$root/build/learner/es-train" ] || bash "$root/deploy/build.sh"
mkdir -p "$out"
echo "benchmark $name: es-train $* ; seeds $seeds -> $out ($(git -C "$root" rev-parse --short HEAD))"
printf '%s\n' $seeds | xargs -P "$jobs" -I{} sh -c \
  "'$root/build/learner/es-train' $* --seed {} --run-dir '$out/seed{}' >'$out/seed{}.log' 2>&1" || true
python3 "$root/bench/summarize_runs.py" --threshold "$threshold" "$out"/seed*/
