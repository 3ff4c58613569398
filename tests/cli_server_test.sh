#!/usr/bin/env bash
# insp against inspectord over real sockets: plan --server, world create/list/delete, export
# --server, mission start, mission report.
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

# The same plan here and on the server, for every option sent (a camera, distances, a gimbal
# grid, a selection box, home) — on a built-in scene, a mesh file and a world file sent to it:
# the same JSON summary and the same plan (viewpoints, tour, the options it records) but for
# the time.
same_plan() {  # same_plan NAME SCENE OPTIONS...
  local name=$1; shift
  "$insp" plan "$@" --json --quiet --out "$work/$name-here.json" >"$work/$name-here.txt"
  "$insp" plan "$@" --server "$ep" --json --quiet --out "$work/$name-there.json" \
    >"$work/$name-there.txt"
  /usr/bin/python3 - "$work/$name" <<'PY' || fail "$name: the plans differ"
import json, sys
base = sys.argv[1]
for kind in ("txt", "json"):
    a, b = (json.load(open(f"{base}-{w}.{kind}")) for w in ("here", "there"))
    for d in (a, b):
        d.pop("planning_time_s", None)
        d.pop("out", None)
    assert a == b, (kind, [k for k in a if a.get(k) != b.get(k)])
plan = json.load(open(f"{base}-here.json"))
assert plan["viewpoints"] and "options" in plan, "no viewpoints or no options recorded"
PY
}
same_plan cube-camera cube --fov 75 --aspect 1.5 --d-min 1.5 --d-max 5 --incidence 50 \
  --yaw-step 45 --pitch-max 60 --min-views 1 --home -9 0 1.5
cp /usr/share/assimp/models/STL/sphereWithHole.stl "$work/site.stl"
same_plan mesh "$work/site.stl" --units cm --cell 0.75 --select-box -20 -20 0 20 20 40
# A fleet (issue 17): the fleet, every sortie's plan and its QGC mission the same planned here
# and on the server (Planner/Plan with drones), and the same summary.
fleet_run() {  # fleet_run WHERE [--server EP]
  local where=$1; shift
  "$insp" plan cube --drones 2 --battery-min 0.8 --quiet --fleet-out "$work/fleet-$where.json" \
    --sortie-dir "$work/sorties-$where" --sortie-qgc "$@" |
    sed -e "s/ (on [^)]*)//; s/planned in .*//; s/-$where//g" >"$work/fleet-$where.txt"
}
fleet_run here
fleet_run there --server "$ep"
cmp "$work/fleet-here.json" "$work/fleet-there.json" || fail "the fleets differ"
diff -r "$work/sorties-here" "$work/sorties-there" || fail "the sortie plans differ"
diff "$work/fleet-here.txt" "$work/fleet-there.txt" || fail "the fleet summaries differ"
[ "$(ls "$work/sorties-there" | grep -c '\.plan$')" -gt 2 ] || fail "no QGC plan per sortie"
# An option out of range: the same message, with the code, from the server.
if "$insp" plan cube --server "$ep" --d-min 3 --d-max 2 2>"$work/err-range.txt"; then
  fail "d_min above d_max was planned"
fi
grep -q "INVALID_ARGUMENT: planner options: d_min (3.000000) must be below d_max" \
  "$work/err-range.txt" || fail "range: $(cat "$work/err-range.txt")"
# A world file (its mesh in a sub-folder, an obstacle, its own units) sent as a bundle: the same
# plan as here, obstacles included.
mkdir -p "$work/cad" && cp "$work/site.stl" "$work/cad/site.stl"
cat >"$work/site.yaml" <<'YAML'
mesh: cad/site.stl
units: 2
obstacles:
  - {name: mast, centre: [3, -1.5, 3], radii: [0.3, 0.3, 3]}
YAML
same_plan world "$work/site.yaml" --cell 0.75
# A mesh referring to a file above its folder cannot be sent by a relative name: said.
printf 'mtllib ../shared.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n' >"$work/cad/up.obj"
printf 'newmtl grey\n' >"$work/shared.mtl"
if "$insp" plan "$work/cad/up.obj" --server "$ep" 2>"$work/err-up.txt"; then
  fail "a mesh referring to ../shared.mtl was sent"
fi
grep -q "outside the mesh's folder" "$work/err-up.txt" || fail "up: $(cat "$work/err-up.txt")"

# The server's worlds and plans from the command line: create a world from the world file, plan
# it, export the plan there — the same bytes as exporting its JSON here — fly that plan in the
# server's simulator; the world cannot be deleted under a running mission.
world=$("$insp" world create "$work/site.yaml" --server "$ep" --json |
  /usr/bin/python3 -c "import json,sys; w=json.load(sys.stdin); assert w['known_obstacles']==0; print(w['world_id'])")
"$insp" world list --server "$ep" --json | /usr/bin/python3 -c "
import json, sys
ids = [w['world_id'] for w in json.load(sys.stdin)]
assert $world in ids, ids" || fail "world $world not listed"
line=$("$insp" plan "$work/site.yaml" --server "$ep" --cell 0.75 --quiet --out "$work/served.json")
plan_id=$(sed -n 's/.*, plan \([0-9]*\)).*/\1/p' <<<"$line")
[ -n "$plan_id" ] || fail "no plan id in: $line"
"$insp" export "$plan_id" --server "$ep" --format qgc --out "$work/there.plan" >/dev/null
"$insp" export "$work/served.json" --format qgc --out "$work/here.plan" >/dev/null
cmp -s "$work/there.plan" "$work/here.plan" || fail "the server's export differs from the local one"
# 0° N 0° E is a home like any other (it once meant "the default").
"$insp" export "$plan_id" --server "$ep" --format wpl --home-lat 0 --home-lon 0 \
  --out "$work/there.wpl" >/dev/null
"$insp" export "$work/served.json" --format wpl --home-lat 0 --home-lon 0 \
  --out "$work/here.wpl" >/dev/null
cmp -s "$work/there.wpl" "$work/here.wpl" || fail "the server's export at 0, 0 differs"
if "$insp" export 999 --server "$ep" --format qgc --out "$work/none.plan" 2>"$work/err-plan.txt"; then
  fail "plan 999 was exported"
fi
grep -q "NOT_FOUND" "$work/err-plan.txt" || fail "plan 999: $(cat "$work/err-plan.txt")"
flown=$("$insp" mission start --plan-id "$plan_id" --server "$ep" --method p2p --simulate \
  --speed 1 2>/dev/null)  # in real time: it flies while the delete is tried
[[ "$flown" =~ ^[0-9a-f]{32}$ ]] || fail "mission start --plan-id printed '$flown'"
planned_world=$("$insp" world list --server "$ep" --json | /usr/bin/python3 -c "
import json, sys
print([w for w in json.load(sys.stdin) if w['known_obstacles'] == 1][-1]['world_id'])")
if "$insp" world delete "$planned_world" --server "$ep" 2>"$work/err-delete.txt"; then
  fail "a world was deleted under a running mission"
fi
grep -q "FAILED_PRECONDITION" "$work/err-delete.txt" || fail "delete: $(cat "$work/err-delete.txt")"
"$insp" world delete "$world" --server "$ep" >/dev/null
if "$insp" mission start --world-id "$world" --server "$ep" 2>"$work/err-gone.txt"; then
  fail "a mission started on a deleted world"
fi
grep -q "NOT_FOUND" "$work/err-gone.txt" || fail "deleted world: $(cat "$work/err-gone.txt")"

# A server-simulated mission with sensed obstacles: the server says so; sensor flags without
# --obstacles sensed are refused before anything is sent.
sensed=$("$insp" mission start cube-clutter-mesh --server "$ep" --simulate --time-budget 2 \
  --obstacles sensed --sensor-noise 0.05 2>"$work/sensed.txt")  # 2 simulated s: it ends soon
[[ "$sensed" =~ ^[0-9a-f]{32}$ ]] || fail "mission start --obstacles sensed printed '$sensed'"
grep -q "obstacles sensed, flown by the server" "$work/sensed.txt" ||
  fail "sensed start: $(cat "$work/sensed.txt")"
if "$insp" mission start cube --server "$ep" --sensor-noise 0.05 2>"$work/err-sensor.txt"; then
  fail "--sensor-noise was taken without --obstacles sensed"
fi
grep -q "need --obstacles sensed" "$work/err-sensor.txt" ||
  fail "sensor flag: $(cat "$work/err-sensor.txt")"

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
