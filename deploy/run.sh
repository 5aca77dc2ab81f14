#!/usr/bin/env bash
# The main job, from a fresh machine: install, build, then train ES-TD3 (K=2, alpha=0.2) on Hopper-v2.
# Extra arguments go to es-train and override these defaults (e.g. --steps 1000000 --seed 3).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/deploy/build.sh"
exec "$root/build/learner/es-train" --env Hopper-v2 --algo td3 --critics 2 --es-alpha 0.2 --steps 300000 "$@"
