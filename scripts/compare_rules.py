#!/usr/bin/env python3
"""The fixed methods do not depend on the event rule: compare the fixed-method rows of two
sweeps that differ only in ``robot.event_end`` (same seeds, sizes, costs), delivery column
by delivery column, and say how many pairs are equal and how many events each rule made.

Run: ``.venv/bin/python scripts/compare_rules.py docs/results/resolved/fig2a docs/results/fig2a``
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

FIXED = ("noise", "aggression", "repel")


def rows(d: Path) -> dict[tuple[str, str, str, str], dict[str, str]]:
    with (d / "results.csv").open(newline="") as f:
        return {(r["cost"], r["selector"], r["robots"], r["seed"]): r for r in csv.DictReader(f)
                if r["selector"] in FIXED}


def main() -> int:
    if len(sys.argv) != 3 or not all((Path(a) / "results.csv").is_file() for a in sys.argv[1:]):
        print("compare_rules.py: give two results directories (DIR/results.csv)", file=sys.stderr)
        return 2
    a, b = rows(Path(sys.argv[1])), rows(Path(sys.argv[2]))
    common = sorted(set(a) & set(b))
    cols = [c for c in next(iter(a.values())) if c == "pucks_delivered" or c.startswith("delivered_at_")]
    differ = [k for k in common if any(a[k][c] != b[k][c] for c in cols)]
    rules = ({a[k]["robot.event_end"] for k in common}, {b[k]["robot.event_end"] for k in common})
    print(f"{len(common)} fixed-method rows in both ({sys.argv[1]}: robot.event_end {sorted(rules[0])}; "
          f"{sys.argv[2]}: {sorted(rules[1])}); columns {', '.join(cols)}")
    print(f"equal deliveries: {len(common) - len(differ)}; different: {len(differ)}")
    for k in differ[:10]:
        print("  differs:", "/".join(k))
    for sel in FIXED:
        ka = [k for k in common if k[1] == sel]
        ea = sum(int(a[k]["conflicts"]) for k in ka)
        eb = sum(int(b[k]["conflicts"]) for k in ka)
        print(f"  {sel}: events {ea} -> {eb} over {len(ka)} trials")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
