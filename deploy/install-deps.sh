#!/usr/bin/env bash
# Installs the Debian 12 packages es-rl builds against; a no-op when all are present.
#   --bench   also the packages only bench/perf.sh needs: the PyTorch peer (python3-torch, python3-numpy) and
#             OpenBLAS (without it torch falls back to the netlib reference BLAS, at about 6 GFLOP/s).
set -euo pipefail
packages=(
  build-essential cmake pkg-config
  libeigen3-dev libmujoco-dev libqhull-dev
  libzmq3-dev cppzmq-dev
  libprotobuf-dev protobuf-compiler
  libspdlog-dev libfmt-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libhdf5-dev zlib1g-dev
  python3 python3-numpy python3-h5py
)
case ${1:-} in
  "") ;;
  --bench) packages+=(python3-torch python3-numpy libopenblas0-pthread) ;;
  *) echo "install-deps.sh: unknown option '$1' (known: --bench)" >&2; exit 2 ;;
esac
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "es-rl: installing ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
