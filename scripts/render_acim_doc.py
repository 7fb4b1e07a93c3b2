#!/usr/bin/env python3
"""Render docs/acim.md's generated section from the shipped thresholds files.

    .venv/bin/python scripts/render_acim_doc.py        # rewrites the section in place

The section between the BEGIN GENERATED and END GENERATED markers quotes, for each
world's shipped file (``ei_coordination.selectors.acim.SHIPPED``), the command that made it, its
seeds and sizes, the learned tables and the per-(size, method) means it was learned from.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from ei_coordination.selectors.acim import SHIPPED

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "acim.md"
DATA = ROOT / "src" / "ei_coordination" / "ei_coordination"


def render(world: str, resource: str) -> str:
    d = json.loads((DATA / resource).read_text())
    p = d["provenance"]
    out = [f"### The {world} world: `{resource.split('/')[-1]}`", "",
           "Made by this command, run from the repository root:", "", "```sh", p["command"], "```", "",
           f"Seeds: {', '.join(map(str, p['seeds']))} (the same seeds for every size, method and cost "
           f"scenario: common random numbers); group sizes {', '.join(map(str, p['sizes']))}; "
           f"{p['duration_s']:g} s per trial; package version {p['package_version']}, source revision "
           f"`{p['source_revision']}`; CCC window {p['ccc']['window_s']:g} s, fuel weight "
           f"{p['ccc']['fuel_weight']:g}.", "", "The learned tables, as the file holds them:", "", "```json",
           json.dumps({k: d[k] for k in ("fuel_aware", "fuel_unaware")}, indent=2), "```", ""]
    for name, v in p["variants"].items():
        fw = p["ccc"]["fuel_weight"] if name == "fuel_aware" else 0
        out += [f"**{name}** (trials under cost scenario `{v['cost_scenario']}`, fuel weight {fw:g}): "
                "per (size, method) mean over the seeds", "",
                "| robots | method | deliveries (per seed) | mean | time-avg delivered | mean CCC | "
                "coordination share | robots out of fuel |",
                "| ---: | --- | --- | ---: | ---: | ---: | ---: | ---: |"]
        best = {}
        for r in v["results"]:
            b = best.get(r["robots"])
            if b is None or r["deliveries_mean"] > b["deliveries_mean"]:
                best[r["robots"]] = r
        for r in v["results"]:
            m = f"**{r['method']}**" if best[r["robots"]] is r else r["method"]
            out.append(f"| {r['robots']} | {m} | {', '.join(map(str, r['deliveries']))} | "
                       f"{r['deliveries_mean']:.2f} | {r['delivered_time_avg_mean']:.2f} | "
                       f"{r['ccc_mean']:.4f} | {r['coordination_share_mean']:.4f} | "
                       f"{r['dead_robots_mean']:.2f} |")
        out += ["", "Most deliveries per size (bold; the rule's ties aside): " + ", ".join(
            f"{n}: {r['method']} at CCC {r['ccc_mean']:.4f}" for n, r in best.items()) + ".", ""]
    return "\n".join(out)


def main() -> None:
    text = DOC.read_text()
    body = "\n".join(render(w, r) for w, r in SHIPPED.items())
    new = re.sub(r"(<!-- BEGIN GENERATED[^\n]*-->\n).*?(<!-- END GENERATED -->)",
                 lambda m: m.group(1) + "\n" + body + "\n" + m.group(2), text, flags=re.S)
    DOC.write_text(new)


if __name__ == "__main__":
    main()
