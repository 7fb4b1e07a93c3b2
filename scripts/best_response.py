#!/usr/bin/env python3
"""The best-response check: at EI's own method shares, which method gets the lower EI?

    .venv/bin/python scripts/best_response.py docs/results/fig2a --sizes 25,39 --seeds 0-9 > docs/results/best_response/README.md

For each group size, EI's method shares are read from the committed Figure 2(a) rows
(every EI trial at that size, no costs); the fixed-mix selector ``mix:...`` then draws each
conflict's method with exactly those shares (no learning), over the given seeds (the same
seeds as Figure 2: common random numbers).  Prints, per size, the mean EI of the events of
each method (a robot in that population is better off, by its own reward, with the method
of the lowest EI: the best response to the population), a one-tailed Welch test of the
lowest against each other method, and the mix's deliveries beside EI's and Repel's in the
committed rows of the same seeds.  The mix is the analysis of EI's population, not a
selector anyone would use.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

from scipy import stats

METHODS = ("noise", "aggression", "repel")


def shares(rows: list[dict], n: int) -> dict[str, float]:
    uses = {m: sum(int(r[f"method_uses_{m}"]) for r in rows
                   if r["selector"] == "ei" and int(r["robots"]) == n and r["cost.scenario"] == "none")
            for m in METHODS}
    total = sum(uses.values())
    return {m: uses[m] / total for m in METHODS}


def mix_name(sh: dict[str, float]) -> str:
    w = {m: round(sh[m], 3) for m in METHODS}
    w["repel"] = round(1.0 - w["noise"] - w["aggression"], 3)  # sum exactly 1
    return "mix:" + ",".join(f"{m}={w[m]:.3f}" for m in METHODS)


def one(job: tuple[str, int, int]) -> tuple[str, int, int, int, dict[str, list[float]]]:
    from ei_coordination.config import world_config
    from ei_sim.world.runner import run_trial

    selector, n, seed = job
    cfg = replace(world_config("teambots"), robots=n, selector=selector).validate()
    res = run_trial(cfg, seed)
    ei = {m: [] for m in METHODS}
    for e in res.events:
        ei[e.method.label].append(e.ei)
    return selector, n, seed, res.summary.pucks_delivered, ei


def seed_list(text: str) -> list[int]:
    a, _, b = text.partition("-")
    return list(range(int(a), int(b) + 1)) if b else [int(x) for x in text.split(",")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fig2a", type=Path)
    ap.add_argument("--sizes", default="25,39")
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    rows = list(csv.DictReader((a.fig2a / "results.csv").open()))
    sizes, seeds = [int(x) for x in a.sizes.split(",")], seed_list(a.seeds)
    mixes = {n: mix_name(shares(rows, n)) for n in sizes}
    jobs = [(mixes[n], n, s) for n in sizes for s in seeds]
    with ProcessPoolExecutor(a.workers) as pool:
        out = list(pool.map(one, jobs))
    print("# Best response at EI's own method shares\n")
    print(f"Made by `.venv/bin/python scripts/best_response.py {a.fig2a} --sizes {a.sizes} "
          f"--seeds {a.seeds}` on the default world, no costs, 20-minute trials.  EI's shares "
          "are those of every EI trial of the committed Figure 2(a) at that size; the mix "
          "selector draws each conflict's method with them.  Mean EI of each method's "
          "events (lower is better for the robot that chose it), 95% CI half-width, events.\n")
    for n in sizes:
        sh = shares(rows, n)
        res = [o for o in out if o[1] == n]
        ei = {m: [v for o in res for v in o[4][m]] for m in METHODS}
        print(f"## {n} robots: `{mixes[n]}`\n")
        print("| method | share (EI's) | mean EI | 95% CI | events |")
        print("| --- | ---: | ---: | ---: | ---: |")
        for m in METHODS:
            v = ei[m]
            half = stats.t.ppf(0.975, len(v) - 1) * statistics.stdev(v) / len(v) ** 0.5 if len(v) > 1 else float("nan")
            print(f"| {m} | {sh[m]:.3f} | {statistics.mean(v):.4f} | ±{half:.4f} | {len(v)} |" if v else
                  f"| {m} | {sh[m]:.3f} | - | - | 0 |")
        have = [m for m in METHODS if len(ei[m]) > 1]
        best = min(have, key=lambda m: statistics.mean(ei[m]))
        tests = []
        for m in have:
            if m != best:
                p = stats.ttest_ind(ei[best], ei[m], equal_var=False, alternative="less").pvalue
                tests.append(f"{best} < {m}: p = {p:.2g}")
        print(f"\nLowest mean EI: **{best}** (one-tailed Welch, {'; '.join(tests)}).")
        mix_d = [o[3] for o in res]
        by = {(r["selector"], int(r["seed"])): int(r["pucks_delivered"]) for r in rows
              if int(r["robots"]) == n and r["cost.scenario"] == "none"}
        ei_d = [by[("ei", s)] for s in seeds if ("ei", s) in by]
        rep_d = [by[("repel", s)] for s in seeds if ("repel", s) in by]
        print(f"Deliveries at 20 minutes, seeds {a.seeds}: the mix {statistics.mean(mix_d):.1f}, "
              f"EI {statistics.mean(ei_d):.1f}, Repel {statistics.mean(rep_d):.1f} (Figure 2(a) rows).\n")


if __name__ == "__main__":
    sys.exit(main())
