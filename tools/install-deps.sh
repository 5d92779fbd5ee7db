#!/usr/bin/env bash
# Installs every Debian 12 package that gazed's build, tests and demo need.
# Safe to run repeatedly; needs root (or sudo).
set -euo pipefail

packages=(
  # toolchain and build
  build-essential cmake ninja-build pkg-config git
  # arm64 cross build (tools/test-arm64.sh): compiler and user-mode emulator;
  # the arm64 libraries go to a sysroot (tools/make-arm64-sysroot.sh), not here
  g++-aarch64-linux-gnu qemu-user-static
  # core libraries
  libeigen3-dev libopencv-dev libdlib-dev libdlib-data libblas-dev liblapack-dev
  libtomlplusplus-dev libsystemd-dev libturbojpeg0-dev libjpeg-dev
  # optional backends (each one can be switched off in CMake)
  # (libcamera-ipa: the IPA modules libcamera's vimc and Raspberry Pi
  # pipelines load; without it they list no camera)
  libcamera-dev libcamera-ipa libgpiod-dev gpiod libhidapi-dev libmosquitto-dev
  # tests and benchmarks (mosquitto: the real broker the mqtt tests start;
  # openssl: the TLS tests make their certificates with it)
  mosquitto mosquitto-clients openssl
  libgtest-dev libgmock-dev googletest libbenchmark-dev nlohmann-json3-dev
  # the real face photo the bundled replay is made from
  python-matplotlib-data
  # systemd unit checks
  systemd
  # kernel lab (tests/kernel-lab/run-kernel-lab.sh): qemu, initramfs tools,
  # out-of-tree gpio-sim/vimc build, udevd in the guest; plus the headers of
  # the kernel linux-image-amd64 depends on (below)
  qemu-system-x86 busybox-static cpio kmod gcc make linux-source-6.1 udev
)
lab_kernel=$(apt-cache depends linux-image-amd64 2>/dev/null |
  sed -n 's/.*Depends: linux-image-\([0-9].*\)$/\1/p' | head -1 || true)
if [ -n "$lab_kernel" ]; then packages+=("linux-headers-$lab_kernel"); fi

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
