#!/usr/bin/env bash
# Bad flags to es-actor end with one clear error line and a non-zero exit before it connects anywhere; a replay
# that never answers ends the wait after --connect-timeout with an error naming the endpoint.
set -u
program=$1
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

expect_error "--transitions-per-message 16 is not a multiple of --envs 3" --envs 3 --env Hopper-v2
expect_error "envs" --envs 0 --env Hopper-v2
expect_error "--connect-timeout: must be >= 0, got -1" --connect-timeout -1 --env Hopper-v2
expect_error "--connect-timeout: must be >= 0, got nan" --connect-timeout nan --env Hopper-v2
expect_error "unknown env 'Foo-v9'" --env Foo-v9

# Nothing listens on this port.
source "$(dirname "${BASH_SOURCE[0]}")/../../deploy/free_ports.sh"
port=$(free_base_port 1) || exit 1
start=$(date +%s)
timeout 30 "$program" --env Hopper-v2 --replay "tcp://127.0.0.1:$port" --connect-timeout 2 >"$tmp/out" 2>"$tmp/err"
rc=$?
took=$(($(date +%s) - start))
if [ $rc -eq 0 ] || [ $rc -ge 124 ] || [ $took -gt 10 ]; then
  fail_check "es-actor with no replay and --connect-timeout 2 -> rc=$rc after $took s"
elif ! grep -q "^es-actor: error: gave up waiting for es-replay at tcp://127.0.0.1:$port after 2 s" "$tmp/err"; then
  fail_check "the timeout's error line does not name the endpoint: $(cat "$tmp/err")"
else
  echo "ok: no replay, --connect-timeout 2 -> rc=$rc after $took s: $(grep error "$tmp/err")"
fi
finish_checks es-actor
