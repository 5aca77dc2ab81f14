#!/usr/bin/env bash
# Issue 4's learning checks (not tests; hours on 2 cores). Each line is one bench/learning.sh configuration with
# its bar; pass a name to run one (e.g. bench/online_suite.sh sac-es-hopper), or none to run them all in order.
set -euo pipefail
here=$(dirname "$0")
root=$(cd "$here/.." && pwd)
[ -x "$root/build/tools/es-env" ] || bash "$root/deploy/build.sh"
run() {
  local name=$1 threshold=$2
  shift 2
  if [ -z "${only:-}" ] || [ "$only" = "$name" ]; then "$here/learning.sh" "$name" "$threshold" -- "$@"; fi
}
only=${1:-}
run sac-es-hopper     2500 --env Hopper-v2 --algo sac --es-alpha 0.2 --steps 300000
run td3-es-cheetah    5000 --env HalfCheetah-v2 --algo td3 --es-alpha 0.2 --steps 300000
run td3-es-walker     2000 --env Walker2d-v2 --algo td3 --es-alpha 0.2 --steps 300000
# The same at the TD3 paper's own settings (400-300 networks, Adam 1e-3, batch 100, 1000 start steps), where the
# literature's 300k figures come from; es-train's defaults are the TD3 repository's later ones.
run td3-es-walker-paper 2000 --env Walker2d-v2 --algo td3 --es-alpha 0.2 --steps 300000 \
  --config "$root/bench/td3-paper.toml"
# Short runs that must clearly beat the random policy: a best evaluation above the mean return of 10 episodes of
# uniform random actions plus 3 of their standard deviations (es-env --random-policy). The step-0 evaluation is
# no such baseline: an untrained deterministic policy that barely moves stays healthy, which scores well on Ant.
random_bar() {
  "$root/build/tools/es-env" --env "$1" --random-policy 10 |
    awk -F, -v env="$1" 'NR == 2 { printf "%.1f", $2 + 3 * $3; print "random policy on " env ": " $2 " +- " $3 > "/dev/stderr" }'
}
SEEDS=0 run td3-es-ant-short      "$(random_bar Ant-v2)" --env Ant-v2 --algo td3 --es-alpha 0.2 --steps 100000
SEEDS=0 run td3-es-humanoid-short "$(random_bar Humanoid-v2)" --env Humanoid-v2 --algo td3 --es-alpha 0.2 --steps 100000
SEEDS=0 run td3-es-standup-short  "$(random_bar HumanoidStandup-v2)" --env HumanoidStandup-v2 --algo td3 --es-alpha 0.2 \
  --steps 100000
# REDQ's update rate is the update_ms column of its train.csv.
SEEDS=0 run redq-hopper             0 --env Hopper-v2 --algo redq --steps 50000
