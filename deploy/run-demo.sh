#!/usr/bin/env bash
# Installs what is needed, builds (Release, 2 jobs) and runs the demo: inspectord on a free
# loopback port, insp-sim flying cube-clutter with the on-line method over ZeroMQ (the
# obstacles are unknown to the planner and learned in flight), the summary, the report's
# path, and the server stopped.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake --preset release
cmake --build --preset release
build/bin/insp world info cube-clutter

log=$(mktemp)
build/bin/inspectord --config deploy/inspectord.yaml --endpoint "tcp://127.0.0.1:*" \
  --ws-endpoint "ws://127.0.0.1:*" --pub-endpoint "tcp://127.0.0.1:*" \
  --mission-log build/missions.db >"$log" 2>&1 &
server=$!
trap 'kill -TERM $server 2>/dev/null || true; wait $server 2>/dev/null || true; rm -f "$log"' EXIT
for _ in $(seq 50); do grep -q "listening on" "$log" && break; sleep 0.1; done
endpoint=$(sed -n 's/^inspectord listening on //p' "$log")
echo "inspectord: $endpoint"
build/bin/insp-sim --server "$endpoint" --scene cube-clutter --method online --report demo-mission
/usr/bin/python3 clients/report/plot_mission.py demo-mission/report.json demo-mission
echo "report and plots: $(pwd)/demo-mission"
