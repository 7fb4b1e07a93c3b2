#!/usr/bin/env python3
"""Density: pucks delivered per robot against group size, fixed methods (Figure-2(a) data).

Usage: python scripts/plot_density.py RESULTS_CSV OUT_PNG
Reads a sweep's results.csv (cost none), prints the table and draws one panel per
checkpoint: deliveries per robot (mean over seeds) for each fixed-method selector.
"""

from __future__ import annotations

import csv
import sys
from collections import defaultdict
from statistics import mean

FIXED = ("noise", "aggression", "repel")


def main(results: str, out: str) -> None:
    rows = [r for r in csv.DictReader(open(results)) if r["cost"] == "none" and r["selector"] in FIXED]
    checkpoints = sorted({int(k.split("_")[-1]) for k in rows[0] if k.startswith("delivered_at_")})
    table = defaultdict(list)
    for r in rows:
        for c in checkpoints:
            table[(r["selector"], int(r["robots"]), c)].append(float(r[f"delivered_at_{c}"]) / int(r["robots"]))
    sizes = sorted({int(r["robots"]) for r in rows})
    print("deliveries per robot (mean over seeds)")
    print("selector    checkpoint  " + "  ".join(f"{n:>6d}" for n in sizes))
    for sel in FIXED:
        for c in checkpoints:
            print(f"{sel:<11s} {c:>6d} s   " + "  ".join(f"{mean(table[(sel, n, c)]):6.2f}" for n in sizes))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ei_msgs_py.palette import method_color

    fig, axes = plt.subplots(1, len(checkpoints), figsize=(4.0 * len(checkpoints), 3.6), sharey=True)
    for ax, c in zip(axes, checkpoints):
        for sel in FIXED:
            ax.plot(sizes, [mean(table[(sel, n, c)]) for n in sizes], marker="o", label=sel,
                    color=method_color(sel))  # the project's palette (ei_msgs_py.palette)
        ax.set_title(f"by {c} s")
        ax.set_xlabel("group size (robots)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("pucks delivered per robot")
    axes[0].legend()
    fig.suptitle("Density: deliveries per robot fall as the group grows (no costs)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(*sys.argv[1:3])
