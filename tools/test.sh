#!/usr/bin/env bash
# Installs what is needed, builds, and runs the whole test suite: the host
# tests, then the arm64 tier (tools/test-arm64.sh: cross build, unit tests
# under qemu-aarch64-static). A failure in either fails the script.
#
# Usage: tools/test.sh [--host-only]   (or GAZED_TEST_HOST_ONLY=1)
set -euo pipefail
cd "$(dirname "$0")/.."

host_only=${GAZED_TEST_HOST_ONLY:-0}
for a in "$@"; do
	case "$a" in
	--host-only) host_only=1 ;;
	*) echo "test: unknown argument '$a' (--host-only)" >&2; exit 2 ;;
	esac
done

./tools/install-deps.sh
cmake --preset default
cmake --build --preset default
host_rc=0
ctest --preset default -j2 || host_rc=$?

if [ "$host_only" = 1 ]; then
	echo "test: host tests only (--host-only): the arm64 tier is not run"
	exit "$host_rc"
fi
# The arm64 tier runs even after a host failure, so one CI run reports both.
arm64_rc=0
./tools/test-arm64.sh -j2 || arm64_rc=$?
if [ "$host_rc" -ne 0 ] || [ "$arm64_rc" -ne 0 ]; then
	echo "test: FAILED (host tests: exit $host_rc, arm64 tier: exit $arm64_rc)" >&2
	exit 1
fi
