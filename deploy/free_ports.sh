# shellcheck shell=bash
# Sourced by es-launch and the shell tests. free_base_port COUNT prints a port with COUNT free ports from it
# (free: nothing accepts a connection), at random from 20000 up to the kernel's ephemeral range; it fails when it
# finds none. Below that range, no outgoing connection can hold one of them as its local end, not even a client
# retrying a connect to that very port (TCP self-connect), so a server's bind cannot find it taken.
free_base_port() {
  local count=$1 base i low
  read -r low _ </proc/sys/net/ipv4/ip_local_port_range
  if [ "$low" -le $((20000 + 100 * count)) ]; then
    echo "the ephemeral port range starts at $low: no room below it" >&2
    return 1
  fi
  for _ in $(seq 100); do
    base=$((20000 + RANDOM % (low - 20000 - count)))
    for ((i = 0; i < count; i++)); do
      (exec 3<>"/dev/tcp/127.0.0.1/$((base + i))") 2>/dev/null && continue 2
    done
    echo "$base"
    return 0
  done
  echo "no $count free ports in 20000-$low" >&2
  return 1
}
