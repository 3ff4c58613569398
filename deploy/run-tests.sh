#!/usr/bin/env bash
# Installs what is needed, builds (Release, 2 jobs) and runs the whole test suite (ctest), then
# builds the libFuzzer targets (clang) and runs each for a bounded time (fuzz/run.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake --preset release
cmake --build --preset release
ctest --preset release
bash fuzz/run.sh --seconds "${INSP_FUZZ_SECONDS:-20}"
