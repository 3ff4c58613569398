#!/usr/bin/python3
"""Plots of one mission from its report.json (the thesis' Fig. 7-7/7-8, 7-9, 7-10/7-11, 7-4):
coverage of M_gp over time, accumulated score (4-20) over time, clearance of the drone sphere
to the nearest obstacle and to the mesh over time, and a box plot of the MPC solve times.

Usage: /usr/bin/python3 clients/report/plot_mission.py REPORT.json OUT_DIR
Writes OUT_DIR/coverage.png, score.png, distances.png, solve_times.png.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def photo_times(report):
    return [e["time_s"] for e in report["events"] if e["type"] == "photo"]


def title(report, what):
    return f'{report["scene"]}, {report["method"]}: {what}'


def save(fig, out_dir, name):
    fig.tight_layout()
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv):
    if len(argv) != 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    with open(argv[1]) as f:
        report = json.load(f)
    out_dir = argv[2]
    os.makedirs(out_dir, exist_ok=True)
    tl = report["timeline"]
    t = tl["time_s"]
    photos = photo_times(report)

    fig, ax = plt.subplots(figsize=(7, 3.8))
    ax.plot(t, tl["coverage_gp_pct"], color="#4c72b0", label="coverage of M_gp")
    for p in photos:
        ax.axvline(p, color="grey", alpha=0.15, linewidth=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("coverage [%]")
    ax.set_ylim(0, 105)
    ax.set_title(title(report, f'{report["coverage_gp_pct"]:.1f} % in {report["duration_s"]:.1f} s'))
    ax.grid(alpha=0.3)
    save(fig, out_dir, "coverage.png")

    fig, ax = plt.subplots(figsize=(7, 3.8))
    ax.plot(t, tl["score"], color="#55a868")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("accumulated score (4-20)")
    ax.set_title(title(report, f'score {report["score"]:.1f}'))
    ax.grid(alpha=0.3)
    save(fig, out_dir, "score.png")

    fig, ax = plt.subplots(figsize=(7, 3.8))
    obstacle = [min(c, 20.0) for c in tl["obstacle_clearance_m"]]
    ax.plot(t, obstacle, color="#c44e52", label="drone sphere to nearest obstacle")
    ax.plot(t, tl["mesh_clearance_m"], color="#4c72b0", label="drone sphere to the mesh")
    ax.axhline(0.0, color="black", linewidth=1, label="contact")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("clearance [m]")
    ax.set_ylim(bottom=min(-0.1, min(obstacle + tl["mesh_clearance_m"]) - 0.1))
    ax.set_title(title(report, f'{report["collisions"]} collisions, min '
                       f'{min(report["min_obstacle_clearance_m"], 99):.2f} m / '
                       f'{report["min_mesh_clearance_m"]:.2f} m'))
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, out_dir, "distances.png")

    fig, ax = plt.subplots(figsize=(4, 4))
    solve = [us / 1000.0 for us in report["solve_us"]] or [0.0]
    ax.boxplot([solve], labels=[report["method"]], whis=(1, 99), flierprops={"markersize": 2})
    ax.axhline(50.0, color="red", linestyle="--", linewidth=1, label="50 ms (20 Hz)")
    ax.set_yscale("log")
    ax.set_ylabel("MPC solve time [ms]")
    ms = report["solve_ms"]
    ax.set_title(f'median {ms["median"]:.1f} / p99 {ms["p99"]:.1f} / max {ms["max"]:.1f} ms',
                 fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    save(fig, out_dir, "solve_times.png")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
