#!/usr/bin/env bash
# insp against inspectord over real sockets: plan --server, mission start, mission report.
# Usage: cli_server_test.sh INSP INSPECTORD WORKDIR
set -euo pipefail
insp=$1 daemon=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
"$daemon" --endpoint "tcp://127.0.0.1:*" >"$work/daemon.log" 2>&1 &
pid=$!
trap 'kill -TERM $pid 2>/dev/null || true; wait $pid 2>/dev/null || true' EXIT
fail() { echo "FAIL: $*"; exit 1; }
for _ in $(seq 600); do  # up to 60 s: its solver hosts start first, slower on a loaded machine
  grep -q "listening on" "$work/daemon.log" && break
  kill -0 $pid 2>/dev/null || fail "inspectord exited: $(cat "$work/daemon.log")"
  sleep 0.1
done
ep=$(sed -n 's/^inspectord listening on //p' "$work/daemon.log")
[ -n "$ep" ] || fail "inspectord did not start in 60 s: $(cat "$work/daemon.log")"

out=$("$insp" plan cube --server "$ep" --out "$work/plan.json")
echo "$out"
grep -q "viewpoints" <<<"$out" || fail "plan --server printed no summary"
/usr/bin/python3 -c "import json,sys; p=json.load(open(sys.argv[1])); assert len(p['viewpoints'])>0" \
  "$work/plan.json" || fail "plan.json has no viewpoints"

session=$("$insp" mission start cube --server "$ep" --method p2p 2>/dev/null)
[[ "$session" =~ ^[0-9a-f]{32}$ ]] || fail "mission start printed '$session', not a session token"
report=$("$insp" mission report "$session" --server "$ep" --json)
/usr/bin/python3 -c "import json,sys; r=json.loads(sys.argv[1]); assert r['done'] is False and r['photos']==0" \
  "$report" || fail "report of a new mission: $report"

if "$insp" mission report 0123456789abcdef0123456789abcdef --server "$ep" 2>"$work/err.txt"; then
  fail "an unknown session was reported"
fi
grep -q "NOT_FOUND" "$work/err.txt" || fail "unknown session: $(cat "$work/err.txt")"
echo "cli_server_test: ok"
