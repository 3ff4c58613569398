#!/usr/bin/env bash
# Installs what is needed, builds (Release, 2 jobs) and runs the demo on the built-in scenes.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake --preset release
cmake --build --preset release
build/bin/insp world info aircraft
build/bin/insp world info cube-clutter
