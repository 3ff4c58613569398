#!/usr/bin/env bash
# Installs what is needed, builds (Release, 2 jobs) and runs the demo on the built-in scenes.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake --preset release
cmake --build --preset release
build/bin/insp world info cube-clutter
# The main job: plan the cube (obstacles unknown to the planner), then fly it in the simulator
# with the on-line method; obstacles are learned in flight. Prints the summary and the report.
build/bin/insp mission run cube-clutter --method online --out demo-mission
echo "report and plots: $(pwd)/demo-mission"

