#!/usr/bin/env bash
# es-rl's TD3 and SAC updates against PyTorch (bench/update_parity.py): the same initial weights, batches and
# N(0, 1) draws must give the same losses and weights after several updates. TD3 against the reference
# (bench/td3_reference.py): plain TD3 (actor on Q1), the paper's actor on the critics' mean, and K = 5 with the ES
# penalty on a box other than [−1, 1], all with target smoothing noise. SAC against the speed peer's update
# (bench/torch_peer.py): K = 2 without and K = 5 with the ES penalty, with automatic entropy tuning, and REDQ
# (10 critics, each update's target minimum over its own random 2, the actor and temperature every 3rd update).
# Skipped (77) without torch, which only `deploy/install-deps.sh --bench` installs.
set -u
parity=$1
script=$2
python=/usr/bin/python3
if ! OPENBLAS_NUM_THREADS=1 "$python" -c "import torch" 2>/dev/null; then
  echo "SKIP: $python has no torch (deploy/install-deps.sh --bench installs python3-torch)"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
run_case() {
  if ! "$parity" "$@" --out "$tmp/case.bin"; then
    echo "FAIL: update_parity $*"
    failures=$((failures + 1))
    return
  fi
  local out
  out=$(OPENBLAS_NUM_THREADS=1 "$python" "$script" "$tmp/case.bin" 2>&1)
  echo "update_parity $*: ${out##*$'\n'}"
  if [[ "${out##*$'\n'}" != PASS* ]]; then
    echo "$out"
    failures=$((failures + 1))
  fi
}
run_case --algo td3 --critics 2 --es-alpha 0 --actor-critics 1 --updates 12
run_case --algo td3 --critics 2 --es-alpha 0.2 --updates 12
run_case --algo td3 --critics 5 --es-alpha 0.5 --half-range 0.4 --obs-dim 11 --act-dim 3 --updates 12
run_case --algo sac --critics 2 --es-alpha 0 --updates 12
run_case --algo sac --critics 5 --es-alpha 0.5 --obs-dim 11 --act-dim 3 --updates 12
run_case --algo sac --critics 10 --target-subset 2 --policy-delay 3 --obs-dim 11 --act-dim 3 --updates 12
exit $((failures > 0))
