#!/usr/bin/env bash
# Issue 2's learning check: ES-TD3 (K=2, alpha=0.2) on Hopper-v2 for 300k env steps, 3 seeds; a best evaluation
# return >= 2500 on at least 2 of 3 seeds is the bar (TD3 reaches ~3000 by then in the literature). Extra es-train
# flags replace the defaults they set.
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$root/deploy/flag_defaults.sh"
defaults=(--env Hopper-v2 --algo td3 --critics 2 --es-alpha 0.2 --steps 300000)
merge_defaults defaults "$@"
exec "$root/bench/learning.sh" hopper-es-td3 2500 -- "${merged[@]}"
