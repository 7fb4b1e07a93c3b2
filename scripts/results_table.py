#!/usr/bin/env python3
"""The README's side-by-side table of Figure 2(a): for each analysed results directory
(``ei-forage analyze``'s ``points.csv`` and ``regime.csv``), per group size, the mean
deliveries of Repel, ACIM and EI at a checkpoint, EI over Repel, and EI's and Repel's
``coordination_share`` and decisions per robot-minute (the trials' mean ``conflicts``, one
decision an event, over robots x the trial's minutes: the same number as the summary's
``decisions_per_robot_min``, and known for sweeps made before that field); a ceiling cell (the best fixed
method at 95 % of the pucks or more, ``points.csv``'s ``ceiling``) is marked.

Run: ``.venv/bin/python scripts/results_table.py LABEL=DIR [LABEL=DIR ...] [--checkpoint 1200]``
e.g. ``scripts/results_table.py default=docs/results/fig2 centre=docs/results/centre/fig2a
resolved=docs/results/resolved/fig2``.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path


def read(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def table(label: str, d: Path, checkpoint: str, minutes: float) -> list[str]:
    points = [r for r in read(d / "points.csv") if r["cost"] == "none" and r["checkpoint_s"] == checkpoint]
    regime = [r for r in read(d / "regime.csv") if r["cost"] == "none"]
    mean = {(r["selector"], int(r["robots"])): float(r["mean"]) for r in points}
    decisions = {(r["selector"], int(r["robots"])): float(r["conflicts_mean"]) / (int(r["robots"]) * minutes)
                 for r in points}
    ceiling = {int(r["robots"]) for r in points if r.get("ceiling") == "1"}
    reg = {(r["selector"], int(r["robots"])): r for r in regime}
    sizes = sorted({n for (_, n) in mean})
    out = []
    for n in sizes:
        def cell(sel: str) -> str:
            v = mean.get((sel, n))
            return "" if v is None else f"{v:.1f}"

        def reg_cell(sel: str, field: str) -> str:
            r = reg.get((sel, n))
            return "" if r is None or not r.get(field) else f"{float(r[field]):.2f}"

        def dec(sel: str) -> str:
            v = decisions.get((sel, n))
            return "" if v is None else f"{v:.2f}"

        ratio = (f"{mean[('ei', n)] / mean[('repel', n)]:.2f}"
                 if ("ei", n) in mean and mean.get(("repel", n)) else "")
        mark = " (ceiling)" if n in ceiling else ""
        out.append(f"| {label} | {n}{mark} | {cell('repel')} | {cell('acim')} | {cell('ei')} | {ratio} | "
                   f"{reg_cell('ei', 'coordination_share')} / {reg_cell('repel', 'coordination_share')} | "
                   f"{dec('ei')} / {dec('repel')} |")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", metavar="LABEL=DIR")
    ap.add_argument("--checkpoint", default="1200")
    ap.add_argument("--duration", type=float, default=1200.0, help="the trials' length, s (default 1200)")
    args = ap.parse_args()
    lines = [f"| world | robots | Repel | ACIM | EI | EI / Repel | coordination share, EI / Repel | "
             f"decisions per robot-minute, EI / Repel |",
             "| --- | ---: | ---: | ---: | ---: | ---: | --- | --- |"]
    for spec in args.dirs:
        label, sep, d = spec.partition("=")
        if not sep or not (Path(d) / "points.csv").is_file() or not (Path(d) / "regime.csv").is_file():
            print(f"results_table.py: {spec!r} is not LABEL=DIR with DIR/points.csv and DIR/regime.csv",
                  file=sys.stderr)
            return 2
        lines += table(label, Path(d), args.checkpoint, args.duration / 60.0)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
