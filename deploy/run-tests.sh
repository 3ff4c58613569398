#!/usr/bin/env bash
# Installs what is needed, builds (Release, 2 jobs) and runs the whole test suite (ctest).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake --preset release
cmake --build --preset release
ctest --preset release
