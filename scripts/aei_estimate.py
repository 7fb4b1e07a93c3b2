#!/usr/bin/env python3
"""How far the aligned EI's estimate is from the truth (docs/aei.md).

Runs ``aei-oracle`` trials (the oracle's events record both E_k as the simulator has it,
``other_ei``, and what the robot's own tracker estimated, ``other_ei_estimate``) and
prints, per group size and cost scenario, over every event: the share of events where
the two are equal, the mean error (estimate - truth), the mean absolute error, their
correlation, and the shares of events with E_k = 0 and = 1 by each.  Writes the table as
Markdown to ``--out`` when given.

Run: ``.venv/bin/python scripts/aei_estimate.py [--robots 15 39] [--seeds 10]
[--costs none known] [--out docs/results/aei/estimate.md]``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ei_coordination.config import TrialConfig
from ei_sim.world.runner import run_trial


def measure(robots: int, seeds: int, cost: str, duration: float, by_method: dict) -> dict:
    est, true = [], []
    for seed in range(seeds):
        base = TrialConfig(robots=robots, selector="aei-oracle", duration_s=duration)
        cfg = replace(base, cost=replace(base.cost, scenario=cost)).validate()
        for e in run_trial(cfg, seed).events:
            est.append(e.other_ei_estimate)
            true.append(e.other_ei)
            by_method.setdefault((cost, robots, e.method.label), []).append(
                (e.ei, e.other_ei, e.other_ei_estimate))
    a, b = np.array(est), np.array(true)
    return {"events": a.size, "equal": float(np.mean(a == b)), "bias": float(np.mean(a - b)),
            "mae": float(np.mean(np.abs(a - b))),
            "corr": float(np.corrcoef(a, b)[0, 1]) if a.size > 1 and a.std() > 0 and b.std() > 0
            else float("nan"),
            "est0": float(np.mean(a == 0.0)), "true0": float(np.mean(b == 0.0)),
            "est1": float(np.mean(a == 1.0)), "true1": float(np.mean(b == 1.0)),
            "mean_est": float(a.mean()), "mean_true": float(b.mean())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, nargs="+", default=[15, 39])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--costs", nargs="+", default=["none", "known"])
    ap.add_argument("--duration", type=float, default=1200.0)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    lines = [f"E_k estimated by the robot against the simulator's truth, `aei-oracle` trials, "
             f"seeds 0-{args.seeds - 1}, {args.duration:g} s, default world "
             f"(`scripts/aei_estimate.py {' '.join(sys.argv[1:])}`)", "",
             "| cost | robots | events | equal | mean estimate | mean truth | bias | MAE | "
             "corr | estimate 0 / truth 0 | estimate 1 / truth 1 |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    by_method: dict = {}
    for cost in args.costs:
        for n in args.robots:
            m = measure(n, args.seeds, cost, args.duration, by_method)
            lines.append(
                f"| {cost} | {n} | {m['events']} | {m['equal']:.1%} | {m['mean_est']:.3f} | "
                f"{m['mean_true']:.3f} | {m['bias']:+.3f} | {m['mae']:.3f} | {m['corr']:.2f} | "
                f"{m['est0']:.0%} / {m['true0']:.0%} | {m['est1']:.0%} / {m['true1']:.0%} |")
            print(lines[-1], flush=True)
    lines += ["", "Per method, over the same events (the oracle's own choices): the share of "
              "events, the mean EI of the robot itself, the mean true E_k of the robot it met, "
              "their sum (the aligned cost the oracle learns from; lower is better) and its standard deviation over events, and the "
              "mean estimated E_k", "",
              "| cost | robots | method | share | EI | E_k true | EI + E_k | sd of EI + E_k | E_k estimated |",
              "| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for cost in args.costs:
        for n in args.robots:
            total = sum(len(v) for (c, r, _), v in by_method.items() if (c, r) == (cost, n))
            for (c, r, label), v in sorted(by_method.items()):
                if (c, r) != (cost, n):
                    continue
                x = np.array(v)
                lines.append(f"| {cost} | {n} | {label} | {len(v) / total:.2f} | "
                             f"{x[:, 0].mean():.3f} | {x[:, 1].mean():.3f} | "
                             f"{(x[:, 0] + x[:, 1]).mean():.3f} | "
                             f"{(x[:, 0] + x[:, 1]).std(ddof=1):.3f} | {x[:, 2].mean():.3f} |")
    print("\n".join(lines[-(len(by_method) + 5):]))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
