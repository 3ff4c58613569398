#!/usr/bin/python3
"""Box plot of per-iteration MPC solve times from insp-bench-mpc's JSON (like the thesis'
Fig. 7-4): one box per (triangles, obstacles) configuration, the 50 ms real-time period and the
2 / 5 ms targets marked.

Usage: /usr/bin/python3 clients/report/plot_mpc_bench.py BENCH.json OUT.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402


def main(argv):
    if len(argv) != 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    with open(argv[1]) as f:
        rows = json.load(f)
    if not rows or any("solve_ms" not in r for r in rows):
        print(f"{argv[1]}: no per-solve times (run insp-bench-mpc --json)", file=sys.stderr)
        return 1
    obstacle_counts = sorted({r["obstacles"] for r in rows})
    colours = ["#4c72b0", "#dd8452", "#55a868", "#c44e52"]
    fig, ax = plt.subplots(figsize=(max(6, 0.55 * len(rows) + 2), 4.5))
    labels, data, box_colours = [], [], []
    for r in sorted(rows, key=lambda r: (r["triangles"], r["obstacles"])):
        labels.append(f'{r["triangles"]}\n{r["obstacles"]} obs')
        data.append(r["solve_ms"])
        box_colours.append(colours[obstacle_counts.index(r["obstacles"]) % len(colours)])
    boxes = ax.boxplot(data, labels=labels, whis=(1, 99), showfliers=True, patch_artist=True,
                       flierprops={"markersize": 3})
    for patch, colour in zip(boxes["boxes"], box_colours):
        patch.set_facecolor(colour)
        patch.set_alpha(0.6)
    ax.axhline(50.0, color="red", linestyle="--", linewidth=1, label="50 ms (20 Hz period)")
    ax.axhline(5.0, color="grey", linestyle=":", linewidth=1, label="5 ms target (1000 + 8)")
    ax.axhline(2.0, color="black", linestyle=":", linewidth=1, label="2 ms target (32 + 1)")
    ax.set_yscale("log")
    ax.set_yticks([1, 2, 5, 10, 20, 50])
    ax.get_yaxis().set_major_formatter(matplotlib.ticker.ScalarFormatter())
    ax.set_ylabel("solve time per MPC iteration [ms]")
    ax.set_xlabel("triangles in the information cost, known obstacles")
    horizon = rows[0].get("horizon", "?")
    ax.set_title(f"On-line MPC, horizon {horizon}, closed loop (whiskers: p1-p99)")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(argv[2], dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
