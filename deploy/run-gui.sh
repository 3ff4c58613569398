#!/usr/bin/env bash
# The browser GUI: inspectord (deploy/inspectord.yaml: tcp 5555, ws 5556 on loopback) and a
# static file server for clients/gui on http://127.0.0.1:8080 (Debian's python3 http.server).
# Open the printed address in a browser on this machine; Ctrl-C stops both.
#   bash deploy/run-gui.sh [--no-build]      env: HTTP_PORT (8080), WS_ENDPOINT (ws://127.0.0.1:5556),
#   MISSION_LOG (build/missions.db)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${1:-}" != "--no-build" ]; then
  bash deploy/install-deps.sh
  cmake --preset release
  cmake --build --preset release
fi
http_port=${HTTP_PORT:-8080}
ws=${WS_ENDPOINT:-ws://127.0.0.1:5556}
build/bin/inspectord --config deploy/inspectord.yaml --ws-endpoint "$ws" \
  --mission-log "${MISSION_LOG:-build/missions.db}" &
server=$!
/usr/bin/python3 -m http.server "$http_port" --bind 127.0.0.1 --directory clients/gui \
  >/dev/null 2>&1 &
files=$!
trap 'kill -TERM $server $files 2>/dev/null || true; wait 2>/dev/null || true' EXIT INT TERM
sleep 1
echo "GUI: http://127.0.0.1:${http_port}/index.html?server=${ws}"
wait $server
