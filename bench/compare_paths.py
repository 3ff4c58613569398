#!/usr/bin/env python3
"""The same mission flown two ways — in process (insp mission run) and through inspectord
(insp-sim) — and their event sequences compared (type, segment, time, triangles). Both fly with
a fixed command latency and an MPC budget no solve reaches, so that neither depends on the
machine's load: any difference is a difference of the paths (issue 19).

  /usr/bin/python3 bench/compare_paths.py --bin build/bin --scene aircraft-clutter \
      --out build/compare-aircraft-clutter        # writes compare.json there; exit 1 on a difference
"""
import argparse
import json
import os
import subprocess
import sys
import time


def events(report):
    return [(e["type"], e["segment"], round(e["time_s"], 6), tuple(e.get("triangles", [])))
            for e in report["events"]]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--scene", default="cube-clutter")
    ap.add_argument("--method", default="online")
    ap.add_argument("--out", required=True)
    ap.add_argument("--latency", default="0.003")
    ap.add_argument("--mpc-budget", default="5")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    fixed = ["--latency", a.latency, "--mpc-budget", a.mpc_budget]
    t0 = time.time()
    subprocess.run([f"{a.bin}/insp", "mission", "run", a.scene, "--method", a.method, "--quiet",
                    "--no-plots", "--out", f"{a.out}/in-process"] + fixed, check=False)
    t1 = time.time()
    server = subprocess.Popen([f"{a.bin}/inspectord", "--endpoint", "tcp://127.0.0.1:*",
                               "--mission-log", f"{a.out}/missions.db"],
                              stdout=subprocess.PIPE, text=True)
    try:
        endpoint = server.stdout.readline().split()[-1]
        subprocess.run([f"{a.bin}/insp-sim", "--server", endpoint, "--scene", a.scene,
                        "--method", a.method, "--quiet", "--timeout", "120",
                        "--report", f"{a.out}/server"] + fixed, check=False)
    finally:
        server.terminate()
        server.wait()
    t2 = time.time()
    local = json.load(open(f"{a.out}/in-process/report.json"))
    remote = json.load(open(f"{a.out}/server/report.json"))
    le, re_ = events(local), events(remote)
    first = next((i for i, (x, y) in enumerate(zip(le, re_)) if x != y), None)
    if first is None and len(le) != len(re_):
        first = min(len(le), len(re_))
    keys = ["end", "coverage_gp_pct", "coverage_feasible_pct", "infeasible_triangles",
            "duration_s", "collisions", "photos", "score"]
    result = {
        "scene": a.scene, "method": a.method, "latency_s": float(a.latency),
        "mpc_time_budget_s": float(a.mpc_budget),
        "events": [len(le), len(re_)], "same_events": first is None,
        "first_difference": None if first is None else {
            "index": first, "in_process": le[first] if first < len(le) else None,
            "server": re_[first] if first < len(re_) else None},
        "in_process": {k: local[k] for k in keys}, "server": {k: remote[k] for k in keys},
        "wall_s": {"in_process": round(t1 - t0, 1), "server": round(t2 - t1, 1)},
    }
    json.dump(result, open(f"{a.out}/compare.json", "w"), indent=2)
    print(json.dumps(result, indent=2))
    same = first is None and all(local[k] == remote[k] for k in
                                 ["end", "infeasible_triangles", "photos", "collisions"])
    sys.exit(0 if same else 1)


if __name__ == "__main__":
    main()
