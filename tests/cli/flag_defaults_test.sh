#!/usr/bin/env bash
# deploy/flag_defaults.sh: the defaults deploy/run.sh and the benchmarks give es-train, merged with the user's flags
# so that no flag reaches es-train twice.
set -u
source "$(dirname "${BASH_SOURCE[0]}")/../../deploy/flag_defaults.sh"
failures=0
defaults=(--env Hopper-v2 --steps 300000 --es-alpha 0.2)

# expect_merged "EXPECTED" ARGS...: merge_defaults gives EXPECTED (words joined by single spaces).
expect_merged() {
  local want=$1
  shift
  merge_defaults defaults "$@"
  if [ "${merged[*]}" = "$want" ]; then
    echo "ok: [$*] -> [${merged[*]}]"
  else
    echo "FAIL: [$*] -> [${merged[*]}], want [$want]"
    failures=$((failures + 1))
  fi
}

expect_merged "--env Hopper-v2 --steps 300000 --es-alpha 0.2"
expect_merged "--env Hopper-v2 --es-alpha 0.2 --steps 1000 --seed 3" --steps 1000 --seed 3
expect_merged "--env Hopper-v2 --es-alpha 0.2 --steps=1000" --steps=1000
expect_merged "--steps 300000 --es-alpha 0.2 --env Walker2d-v2" --env Walker2d-v2
expect_merged "--env Hopper-v2 --steps 300000 --es-alpha 0.2 --es-alpha-x 1" --es-alpha-x 1
expect_merged "--resume runs/x --steps 1000000" --resume runs/x --steps 1000000
expect_merged "--config my.toml" --config my.toml
expect_merged "--config=my.toml --seed 1" --config=my.toml --seed 1

[ $failures -eq 0 ] && echo "all flag-default checks passed"
exit $failures
