#!/usr/bin/env bash
# The main job, from a fresh machine: install, build, then train ES-TD3 (K=2, alpha=0.2) on Hopper-v2 for 300k steps.
# Extra arguments go to es-train and replace the defaults they set (e.g. --steps 1000000 --seed 3); with --config
# or --resume none of these defaults is passed.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$root/deploy/flag_defaults.sh"
bash "$root/deploy/build.sh"
defaults=(--env Hopper-v2 --algo td3 --critics 2 --es-alpha 0.2 --steps 300000)
merge_defaults defaults "$@"
exec "$root/build/learner/es-train" "${merged[@]}"
