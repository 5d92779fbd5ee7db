#!/usr/bin/env bash
# Installs every Debian 12 package that gazed's build, tests and demo need.
# Safe to run repeatedly; needs root (or sudo).
set -euo pipefail

packages=(
  # toolchain and build
  build-essential cmake ninja-build pkg-config git
  # core libraries
  libeigen3-dev libopencv-dev libdlib-dev libdlib-data libblas-dev liblapack-dev
  libtomlplusplus-dev libsystemd-dev libturbojpeg0-dev libjpeg-dev
  # optional backends (each one can be switched off in CMake)
  libcamera-dev libgpiod-dev gpiod libhidapi-dev libmosquitto-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev googletest libbenchmark-dev nlohmann-json3-dev
  # the real face photo the bundled replay is made from
  python-matplotlib-data
  # systemd unit checks
  systemd
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
