#!/usr/bin/python3
"""The fleet's k curve (issue 17): flies a scene's plan with k = 1, 2, 4 … drones in process
(`insp mission run SCENE --plan P --drones K`, fixed latency and MPC budget so that the flights do
not depend on the machine's load), and writes what their fleet reports say as JSON, with a plot
of the fleet's wall-clock against k beside T1/k and the issue's bound 1.25 T1/k.

    /usr/bin/python3 bench/fleet_curve.py --scene aircraft-clutter --plan PLAN.json \\
        --out bench-out/fleet-aircraft-clutter [--drones 1,2,4] [--reuse]

T1 is the k = 1 fleet (one drone, its battery sorties). --reuse takes a k's report.json from
OUT/k<K>/ when it is there (the flights of the aircraft take tens of minutes each). Needs
python3-matplotlib for the plot (Debian's interpreter, /usr/bin/python3); without it the JSON is
still written.
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def fly(args, k, out):
    report = os.path.join(out, "report.json")
    if args.reuse and os.path.exists(report):
        print(f"k = {k}: reusing {report}", flush=True)
    else:
        cmd = [args.insp, "mission", "run", args.scene, "--plan", args.plan, "--drones", str(k),
               "--no-plots", "--quiet", "--latency", str(args.latency),
               "--mpc-budget", str(args.mpc_budget), "--battery-min", str(args.battery_min),
               "--reserve", str(args.reserve), "--out", out]
        print(f"k = {k}: {' '.join(cmd)}", flush=True)
        done = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        print(done.stdout.strip(), flush=True)
        if not os.path.exists(report):
            sys.exit(f"k = {k}: no report ({done.returncode})")
    with open(report) as f:
        return json.load(f)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", required=True)
    p.add_argument("--plan", required=True, help="insp plan SCENE --out PLAN.json")
    p.add_argument("--out", required=True, help="directory: k<K>/ per fleet, curve.json, curve.png")
    p.add_argument("--drones", default="1,2,4")
    p.add_argument("--battery-min", type=float, default=20.0)
    p.add_argument("--reserve", type=float, default=0.2)
    p.add_argument("--latency", type=float, default=0.02)
    p.add_argument("--mpc-budget", type=float, default=5.0)
    p.add_argument("--reuse", action="store_true")
    p.add_argument("--insp", default=os.path.join(ROOT, "build", "bin", "insp"))
    args = p.parse_args()
    ks = sorted({int(k) for k in args.drones.split(",")})
    if not ks or ks[0] != 1:
        sys.exit("--drones must include 1 (T1 is the one-drone fleet)")
    os.makedirs(args.out, exist_ok=True)

    # What a sortie may fly: all but the reserve of a battery that hovers battery_min. Flying at
    # inspection speeds takes within 0.1 % of hover power (planner/fleet.h), so a sortie's flight
    # time against this is its energy against the budget.
    budget_s = 60.0 * args.battery_min * (1.0 - args.reserve)
    runs = []
    for k in ks:
        r = fly(args, k, os.path.join(args.out, f"k{k}"))
        flights = [t for d in r["per_drone"] for t in d["sortie_flight_s"]]
        runs.append({
            "drones": k,
            "fleet_duration_s": r["fleet_duration_s"],
            "sorties": r["sorties"],
            "complete": r["complete"],
            "coverage_feasible_pct": r["coverage_feasible_pct"],
            "collisions": r["collisions"],
            "min_separation_m": r["min_separation_m"],
            "max_drone_energy_fraction": max(d["energy_fraction"] for d in r["per_drone"]),
            "per_drone_duration_s": [d["duration_s"] for d in r["per_drone"]],
            "longest_sortie_flight_s": max(flights),
            "sortie_budget_s": budget_s,
            "sorties_within_budget": all(t <= budget_s for t in flights),
        })
    t1 = runs[0]["fleet_duration_s"]
    for run in runs:
        run["ideal_s"] = t1 / run["drones"]
        run["ratio_to_ideal"] = run["fleet_duration_s"] / run["ideal_s"]
        run["within_1_25"] = run["ratio_to_ideal"] <= 1.25
    doc = {"scene": args.scene, "plan": os.path.abspath(args.plan), "t1_s": t1,
           "battery_min": args.battery_min, "reserve": args.reserve,
           "latency_s": args.latency, "mpc_budget_s": args.mpc_budget, "runs": runs}
    with open(os.path.join(args.out, "curve.json"), "w") as f:
        json.dump(doc, f, indent=2)
    for run in runs:
        print(f"k = {run['drones']}: {run['fleet_duration_s']:.1f} s = "
              f"{run['ratio_to_ideal']:.3f} x T1/k, {run['sorties']} sorties, "
              f"longest sortie {run['longest_sortie_flight_s']:.1f} s of {budget_s:.0f} s, "
              f"collisions {run['collisions']}, separation {run['min_separation_m']}, "
              f"{run['coverage_feasible_pct']:.1f} % of the feasible set")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("no matplotlib: curve.json only")
        return
    fig, ax = plt.subplots(figsize=(5, 3.5))
    xs = [run["drones"] for run in runs]
    ax.plot(xs, [run["fleet_duration_s"] / 60 for run in runs], "o-", label="fleet (flown)")
    ax.plot(xs, [t1 / k / 60 for k in xs], "k--", label="T1 / k")
    ax.plot(xs, [1.25 * t1 / k / 60 for k in xs], ":", color="grey", label="1.25 T1 / k")
    ax.set_xlabel("drones k")
    ax.set_ylabel("fleet duration (simulated min)")
    ax.set_xticks(xs)
    ax.set_title(f"{args.scene}: fleet time against k")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "curve.png"), dpi=120)
    print(f"wrote {os.path.join(args.out, 'curve.json')} and curve.png")


if __name__ == "__main__":
    main()
