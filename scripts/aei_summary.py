#!/usr/bin/env python3
"""The aligned EI's comparison in one table (docs/aei.md, the README's "Beyond the paper").

Reads the Figure 2 sweeps' rows (``docs/results/fig2a``, ``fig2b``, ``fig2c`` by default)
and prints, per cost scenario and group size, the mean pucks delivered at a checkpoint
by EI, ACIM, AEI and the oracle (and Repel where present), the one-tailed Welch p of
"AEI > EI" and "AEI > ACIM" (``analyze.welch``, the analysis' own test), and each
selector's mean ``coordination_share``.  ``--out`` also writes it as Markdown.

Run: ``.venv/bin/python scripts/aei_summary.py [DIR ...] [--checkpoint 1200] [--out F]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ei_sim.experiments.analyze import describe, group, load, welch

ROOT = Path(__file__).resolve().parents[1]
SHOWN = ("ei", "acim", "aei", "aei-oracle", "repel")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="*", type=Path,
                    default=[ROOT / "docs/results" / d for d in ("fig2a", "fig2b", "fig2c")])
    ap.add_argument("--checkpoint", default="1200")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    data = load(args.dirs)
    groups = group(data.rows)
    cp = args.checkpoint
    costs = sorted({c for c, _, _ in groups}, key=["none", "known", "unknown"].index)
    lines = [f"Pucks delivered by {cp} s (mean of 30 seeds) and coordination share, from "
             f"{', '.join(d.name for d in args.dirs)} "
             f"(`scripts/aei_summary.py --checkpoint {cp}`); p: one-tailed Welch t-test of "
             "H1 'AEI delivers more'; * the oracle uses information no robot has.", ""]
    for cost in costs:
        sels = [s for s in SHOWN if any(c == cost and s2 == s for c, s2, _ in groups)]
        if "aei" not in sels:
            continue
        sizes = sorted({r for c, s, r in groups if c == cost and s == "aei"})
        head = " | ".join(("AEI oracle*" if s == "aei-oracle" else s.upper() if s != "repel"
                           else "Repel") for s in sels)
        lines += [f"Cost scenario `{cost}`:", "",
                  f"| robots | {head} | p AEI > EI | p AEI > ACIM | coordination share "
                  f"({', '.join(sels)}) |",
                  "| ---: |" + " ---: |" * len(sels) + " ---: | ---: | --- |"]
        for r in sizes:
            vals = {s: [float(x[f"delivered_at_{cp}"]) for x in groups.get((cost, s, r), [])]
                    for s in sels}
            share = {s: describe([float(x["coordination_share"])
                                  for x in groups.get((cost, s, r), [])]).mean for s in sels}
            p_ei = welch(vals["aei"], vals["ei"], "greater") if vals.get("ei") else float("nan")
            p_acim = (welch(vals["aei"], vals["acim"], "greater") if vals.get("acim")
                      else float("nan"))
            cells = " | ".join(f"{describe(vals[s]).mean:.1f}" for s in sels)
            lines.append(f"| {r} | {cells} | {p_ei:.3g} | {p_acim:.3g} | "
                         + " / ".join(f"{share[s]:.2f}" for s in sels) + " |")
        lines.append("")
    text = "\n".join(lines)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
