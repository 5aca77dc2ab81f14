#!/usr/bin/env bash
# es-rl's performance benchmark (issue 5): learner vs a PyTorch peer, ES overhead, actors vs raw MuJoCo, the
# replay server over loopback, es-launch end to end and single-process es-train, in one run of at most 15
# minutes (--quick: about 3). Prints a table with each target's PASS/MISS and writes the figures as JSON.
# Usage: bash bench/perf.sh [--quick] [--out FILE.json] [--only learner,actor,replay,e2e,train]
# The machine should be otherwise idle: every figure is a rate on shared cores.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/deploy/install-deps.sh" --bench
[ -f "$root/build/CMakeCache.txt" ] || bash "$root/deploy/build.sh"
cmake --build "$root/build" -j"$(nproc)" --target learner_bench machine_bench actor_bench replay_bench es-replay es-actor \
  es-learner es-train >/dev/null
exec /usr/bin/python3 "$root/bench/perf.py" "$@"
