#!/usr/bin/env bash
# Installs what ngrc-control needs on Debian bookworm (run as root). Packages
# already present are not fetched again, so running it twice is cheap.
set -euo pipefail

packages=(
  g++ cmake make git
  libeigen3-dev libcli11-dev libtomlplusplus-dev nlohmann-json3-dev libfmt-dev libtbb-dev
  googletest libgtest-dev libbenchmark-dev librapidcheck-dev
  libmuparser-dev  # plants and feature terms from equations
  gnuplot-nox
  python3  # examples/serve/henon_plant.py (a plant driven by ngrc serve over a pipe)
  clang-format clang-tidy
  clang libclang-rt-14-dev  # the libFuzzer harnesses (fuzz/, cmake --preset fuzz)
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all packages present"
  exit 0
fi

echo "setup: installing ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  echo "setup: need root to install packages (try: sudo $0)" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq "${missing[@]}"
