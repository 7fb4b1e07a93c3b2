#!/usr/bin/env python3
"""Apply docs/calibration.md's targets and selection rule to a calibration sweep.

    .venv/bin/python scripts/calibration_table.py docs/results/calibration > docs/results/calibration/table.md

Reads the sweep's ``results.csv`` (the ``calibrate`` preset: fixed methods, a ``[vary]``
grid), groups the rows by the varied fields, and prints a Markdown table: for every
combination, the best fixed method's mean deliveries at 20 minutes by group size B(n),
Repel's, the largest mean at 10 minutes, the best method's largest mean
``coordination_share``, which of T1, T2, T3 and T6 hold, and the combination the rule
chooses (the forage world's rule: T6 first).  Nothing here looks at EI, ACIM or RND (the
sweep has none).  (The direct world's table of 2026-12-18 was made by this script's
version of that day, before T6.)
"""

from __future__ import annotations

import csv
import json
import sys
from collections import defaultdict
from pathlib import Path

SIZES = (3, 5, 15, 25, 35, 39)
LARGE = (25, 35, 39)
METHODS = ("noise", "aggression", "repel")
HOME_ORDER = {"[0.5, 0.5]": 0, "[0.5, 0.12]": 1, "[0.12, 0.12]": 2}  # centre, side, corner
HOME_NAME = {"[0.5, 0.5]": "centre", "[0.5, 0.12]": "side", "[0.12, 0.12]": "corner"}


def evaluate(rows: list[dict]) -> dict:
    """Means per (method, size) at 600 and 1200 s and of ``coordination_share``, and the
    four targets."""
    at: dict[tuple[str, int], list[tuple[int, int, float]]] = defaultdict(list)
    for r in rows:
        at[(r["selector"], int(r["robots"]))].append(
            (int(r["delivered_at_600"]), int(r["delivered_at_1200"]), float(r["coordination_share"])))
    mean = {k: tuple(sum(x[i] for x in v) / len(v) for i in range(3)) for k, v in at.items()}
    best = {n: max(mean[(m, n)][1] for m in METHODS) for n in SIZES}
    # the best fixed method: most at 20 minutes, then at 10, then the least coordination
    best_method = {n: max(METHODS, key=lambda m: (mean[(m, n)][1], mean[(m, n)][0], -mean[(m, n)][2]))
                   for n in SIZES}
    coord = {n: mean[(best_method[n], n)][2] for n in SIZES}
    max600 = max(mean[(m, n)][0] for m in METHODS for n in SIZES)
    t1 = max600 < 40.0
    peak = max(best.values())
    inner = [n for n in SIZES[1:-1] if best[n] == peak]
    t2 = bool(inner) and peak > best[3] and best[39] < peak
    t3 = all(mean[("repel", n)][1] >= 0.9 * best[n] for n in LARGE)
    t6 = all(coord[n] < 0.5 for n in SIZES)
    return {"mean": mean, "best": best, "best_method": best_method, "max600": max600,
            "coord": coord, "T1": t1, "T2": t2, "T3": t3, "T6": t6,
            "met": int(t1) + int(t2) + int(t3)}


def main() -> None:
    d = Path(sys.argv[1])
    meta = json.loads((d / "sweep.json").read_text())
    keys = list(meta["variants"][0]["values"]) if meta.get("variants") else []
    with open(d / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        groups[tuple(r[k] for k in keys)].append(r)
    results = []
    for combo, rs in groups.items():
        values = dict(zip(keys, combo))
        ev = evaluate(rs)
        results.append((values, ev, len(rs)))

    def nearness(item):
        v = item[0]
        return (not item[1]["T6"], -item[1]["met"], HOME_ORDER.get(v.get("world.home_at"), 9),
                abs(float(v.get("robot.conflict_range", 0.594)) - 0.594),
                abs(float(v.get("robot.conflict_fov_deg", 180.0)) - 180.0),
                abs(float(v.get("robot.repel_max_distance", 1.5)) - 1.5))

    results.sort(key=nearness)
    chosen = results[0]
    print(f"# Calibration: {meta.get('name')} ({len(rows)} trials, seeds {meta['seeds'][0]}-{meta['seeds'][-1]})\n")
    print("Made by `.venv/bin/python scripts/calibration_table.py " + str(d) + "`; targets and rule in "
          "docs/calibration.md.  B(n): the best fixed method's mean deliveries at 20 minutes "
          "with n robots (its initial in brackets: n noise, a aggression, r repel); "
          "max@600: the largest mean at 10 minutes over methods and sizes.  Rows in the "
          "rule's order: the first is chosen.\n")
    print("| home | conflict range | cone | repel max | " + " | ".join(f"B({n})" for n in SIZES)
          + " | repel@25/35/39 | max@600 | max coord | T1 | T2 | T3 | T6 |")
    print("|" + " --- |" * (4 + len(SIZES) + 7))
    for values, ev, _ in results:
        cells = [HOME_NAME.get(values.get("world.home_at"), values.get("world.home_at", "")),
                 values.get("robot.conflict_range", ""), values.get("robot.conflict_fov_deg", ""),
                 values.get("robot.repel_max_distance", "")]
        cells += [f"{ev['best'][n]:.1f} ({ev['best_method'][n][0]})" for n in SIZES]
        cells.append("/".join(f"{ev['mean'][('repel', n)][1]:.1f}" for n in LARGE))
        cells.append(f"{ev['max600']:.1f}")
        cells.append(f"{max(ev['coord'].values()):.2f}")
        cells += ["yes" if ev[t] else "no" for t in ("T1", "T2", "T3", "T6")]
        print("| " + " | ".join(str(c) for c in cells) + " |")
    values, ev, _ = chosen
    missed = [t for t in ("T1", "T2", "T3", "T6") if not ev[t]]
    print(f"\n**Chosen**: {', '.join(f'{k} = {v}' for k, v in values.items())}; "
          f"meets {ev['met'] + int(ev['T6'])} of 4 targets"
          + (f" (misses {', '.join(missed)})" if missed else "") + ".")
    print("\nMean deliveries (at 10 / 20 minutes) and mean coordination_share of the chosen "
          "combination:\n")
    print("| robots | " + " | ".join(METHODS) + " |")
    print("| --- |" + " --- |" * len(METHODS))
    for n in SIZES:
        print(f"| {n} | " + " | ".join(f"{ev['mean'][(m, n)][0]:.1f} / {ev['mean'][(m, n)][1]:.1f}, "
                                        f"{ev['mean'][(m, n)][2]:.2f}" for m in METHODS) + " |")


if __name__ == "__main__":
    main()
