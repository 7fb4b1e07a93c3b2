#!/usr/bin/env python3
"""The sensitivity table of EI's learning parameters, as Markdown.

    .venv/bin/python scripts/sensitivity_table.py docs/results/sensitivity/ei-rho docs/results/sensitivity/ei-gamma ...

For each sweep directory (one ``[vary]`` parameter each): mean deliveries at 20 minutes
(and, in brackets, the share of EI's conflicts resolved with Repel, and the mean
``coordination_share``) per value and group size.  Reported, never chosen from.
"""

from __future__ import annotations

import csv
import json
import statistics
import sys
from pathlib import Path


def main() -> None:
    for d in map(Path, sys.argv[1:]):
        meta = json.loads((d / "sweep.json").read_text())
        (key,) = meta["variants"][0]["values"].keys()
        rows = list(csv.DictReader((d / "results.csv").open()))
        values = list(dict.fromkeys(r[key] for r in rows))
        sizes = sorted({int(r["robots"]) for r in rows})
        print(f"### `{key}` ({d.name}; seeds {meta['seeds'][0]}-{meta['seeds'][-1]})\n")
        print(f"| {key} | " + " | ".join(f"{n} robots" for n in sizes) + " |")
        print("| --- |" + " ---: |" * len(sizes))
        for v in values:
            cells = []
            for n in sizes:
                rs = [r for r in rows if r[key] == v and int(r["robots"]) == n]
                pucks = statistics.mean(int(r["delivered_at_1200"]) for r in rs)
                uses = {m: sum(int(r[f"method_uses_{m}"]) for r in rs) for m in ("noise", "aggression", "repel")}
                repel = uses["repel"] / max(1, sum(uses.values()))
                coord = statistics.mean(float(r["coordination_share"]) for r in rs)
                cells.append(f"{pucks:.1f} ({repel:.2f}, {coord:.2f})")
            print(f"| {v} | " + " | ".join(cells) + " |")
        print()


if __name__ == "__main__":
    main()
