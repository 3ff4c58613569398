#!/usr/bin/env bash
# The planner's time and memory against the triangle count (issue 15): the aircraft at ~10k,
# 31k, 126k, 283k and 1.13M triangles (insp-bench-planner's aircraft-10k, aircraft and
# aircraft-xN rows, surface candidates), each in a process of its own so that its peak resident
# set is its own, into one JSON array, and a table on stdout.
#   bash bench/planner_scale.sh [OUT.json] [SCENES...]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-planner_scale.json}
shift || true
scenes=("$@")
[ ${#scenes[@]} -gt 0 ] || scenes=(aircraft-10k aircraft aircraft-x4 aircraft-x9 aircraft-x36)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for s in "${scenes[@]}"; do
  build/bin/insp-bench-planner --scenes "$s" --candidates surface --json "$work/$s.json" >/dev/null
done
/usr/bin/python3 - "$out" "$work" "${scenes[@]}" <<'PY'
import json, sys
out, work, scenes = sys.argv[1], sys.argv[2], sys.argv[3:]
rows = [json.load(open(f"{work}/{s}.json"))[0] for s in scenes]
json.dump(rows, open(out, "w"), indent=2)
print(f"{'scene':14} {'triangles':>10} {'scored on':>10} {'plan s':>7} {'load s':>7} "
      f"{'views':>6} {'tour m':>7} {'coverage %':>10} {'peak MB':>8}")
for r in rows:
    print(f"{r['scene']:14} {r['triangles']:>10} {r['scoring_triangles']:>10} "
          f"{r['planning_time_s']:>7.2f} {r['load_s']:>7.2f} {r['viewpoints']:>6} "
          f"{r['tour_length_m']:>7.1f} {r['coverage_mesh_pct']:>10.2f} {r['peak_rss_mb']:>8.0f}")
base = next((r for r in rows if r["scene"] == "aircraft"), rows[0])
for r in rows:
    if base["planning_time_s"] <= 0 or base["triangles"] <= 0:
        break
    growth = (r["planning_time_s"] / base["planning_time_s"]) / (r["triangles"] / base["triangles"])
    print(f"{r['scene']}: time ratio / triangle ratio against {base['scene']} = {growth:.2f}")
PY
