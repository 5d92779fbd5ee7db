#!/usr/bin/env bash
# Installs what is needed, builds, and runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."

./tools/install-deps.sh
cmake --preset default
cmake --build --preset default
ctest --preset default -j2
