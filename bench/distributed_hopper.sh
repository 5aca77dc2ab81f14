#!/usr/bin/env bash
# Learning benchmark (not a test): distributed ES-TD3 (K=2, alpha=0.2) on Hopper-v2 for 300k fleet env steps,
# es-replay + es-learner + 2 es-actors on this machine through es-launch. Prints the best evaluation return
# (eval.csv) and the fleet's figures (fleet.csv): transitions/s in, updates/s, weight lag, policy age and where
# time waits.
# Usage: bench/distributed_hopper.sh [out-dir] [training flags, which replace the defaults above...]
# Environment: STEPS (300000), ACTORS (2), SEED (0), BUILD (the repository's build/).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:-$root/runs/bench-distributed-hopper-$(date +%Y%m%d-%H%M%S)}
shift || true
steps=${STEPS:-300000}
actors=${ACTORS:-2}
seed=${SEED:-0}
build=${BUILD:-$root/build}
[ -x "$build/learner/es-learner" ] || bash "$root/deploy/build.sh"
echo "benchmark: distributed ES-TD3 K=2 alpha=0.2, Hopper-v2, $steps steps, $actors actors, seed $seed -> $out"
source "$root/deploy/flag_defaults.sh"
defaults=(--env Hopper-v2 --algo td3 --critics 2 --es-alpha 0.2 --steps "$steps" --seed "$seed")
merge_defaults defaults "$@"  # the extra flags replace these defaults: es-learner refuses a flag given twice
status=0
"$root/deploy/es-launch" --actors "$actors" --bin "$build" --run-dir "$out" -- "${merged[@]}" || status=$?
[ "$status" = 0 ] || echo "es-launch exited with status $status (see $out/logs)"

python3 - "$out" <<'EOF'
import csv, os, statistics, sys

run = sys.argv[1]
def rows(name):
    path = os.path.join(run, name)
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]

evals = rows("eval.csv")
best = max(evals, key=lambda r: r["return_mean"])
print(f"\nbest eval return {best['return_mean']:.1f} at {best['env_steps']:.0f} env steps; "
      f"final {evals[-1]['return_mean']:.1f} at {evals[-1]['env_steps']:.0f}; wall {evals[-1]['wall_s'] / 60:.1f} min")

fleet = rows("fleet.csv")
# Each row covers the interval since the previous one; the rows after the random warm-up count.
training = [(cur, cur["wall_s"] - prev["wall_s"]) for prev, cur in zip(fleet, fleet[1:]) if cur["updates_per_s"] > 0]
if not training:
    sys.exit("fleet.csv has no interval with updates")
span = sum(dt for _, dt in training)
rate = lambda col: sum(r[col] * dt for r, dt in training) / span
share = lambda col: 100 * sum(r[col] for r, _ in training) / span
lags = [r for r, _ in training if r["weight_lag_mean"] == r["weight_lag_mean"]]  # NaN before actors use weights
last = training[-1][0]
print(f"while training ({span / 60:.1f} min): {rate('transitions_in_per_s'):.0f} transitions/s in, "
      f"{rate('samples_out_per_s'):.0f} samples/s out, {rate('updates_per_s'):.0f} updates/s")
if lags:
    print(f"weight lag (updates): mean {statistics.mean(r['weight_lag_mean'] for r in lags):.1f}, "
          f"max {max(r['weight_lag_max'] for r in lags):.0f}; policy age (updates): "
          f"mean {statistics.mean(r['policy_age_mean'] for r in lags):.0f}, "
          f"max {max(r['policy_age_max'] for r in lags):.0f}")
print(f"waiting: the learner for samples {share('learner_wait_s'):.0f}% of the time, an actor on acks "
      f"{share('actor_ack_wait_s'):.0f}%, the replay's limiter holding inserts {share('insert_wait_s'):.0f}% "
      f"and samples {share('sample_wait_s'):.0f}%; {last['lost_batches']:.0f} batches lost, "
      f"{last['refused_messages']:.0f} messages refused")
EOF
exit "$status"
