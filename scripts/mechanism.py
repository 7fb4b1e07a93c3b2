#!/usr/bin/env python3
"""The mechanism behind EI's deliveries (docs/mechanism.md): per event rule, selector,
group size and method, the distributions of I_a, I_p and EI, decisions per robot, the
share of events ended by the method's timeout, and what a robot's choice does to its
partner's next passive interval.

Runs headless trials with their conflict events (the Python API, no ROS): the fixed
methods (homogeneous populations) and EI (its learned shares), under the default rule
(``robot.event_end = timeout``), the rule of 2026-12-20 (``resolved``) and, for EI, the
default rule with ``robot.active_until = clear``.  Writes two tidy tables to ``--out``:

* ``events.csv``: one row per (rule, selector, robots, method): events, decisions per
  robot-minute (all methods of the trial), mean deliveries, the share of events ended
  by the timeout, and the mean, median, 10th and 90th percentiles of I_a, I_p (s) and EI;
* ``partner.csv``: one row per (rule, selector, robots, own method, partner's method):
  for each event of a robot with another (its partner), the partner's event whose active
  interval ends at the event's start or later (the one it is in, or its next), and the
  mean and median of that event's I_p.

and prints both as Markdown.  A trial is a pure function of (config, seed): the tables
re-run identically.

Run: ``.venv/bin/python scripts/mechanism.py --sizes 15,39 --seeds 0-4 --out docs/results/mechanism``
"""

from __future__ import annotations

import argparse
import csv
import sys
from bisect import bisect_left
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

#: (rule label, robot config overrides)
RULES = {"timeout": {"event_end": "timeout"},
         "resolved": {"event_end": "resolved"},
         "timeout+clear": {"event_end": "timeout", "active_until": "clear"}}
SELECTORS = ("noise", "aggression", "repel", "ei")
METHODS = ("noise", "aggression", "repel")


def parse_seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def one_trial(job: tuple[str, str, int, int, float]) -> dict:
    """One trial's events, reduced to what the tables need."""
    from ei_coordination.config import from_mapping
    from ei_sim.world.runner import run_trial

    rule, selector, robots, seed, duration = job
    cfg = from_mapping({"robots": robots, "selector": selector, "duration_s": duration,
                        "robot": RULES[rule]})
    res = run_trial(cfg, seed)
    evs = res.events
    per: dict[str, list[tuple[float, float, float, int]]] = defaultdict(list)
    for e in evs:
        per[e.method.label].append((e.i_active, e.i_passive, e.ei, int(e.timeouts > 0)))
    # the partner's next passive interval: robot i's event with j at tick t, and j's first
    # event whose active interval ends at t or later (the one j is in, or its next)
    own: dict[int, list] = defaultdict(list)
    for e in evs:
        own[e.robot].append(e)
    for v in own.values():
        v.sort(key=lambda f: f.start_tick)
    ends = {r: [f.active_end_tick for f in v] for r, v in own.items()}  # rising with the starts
    pairs: dict[tuple[str, str], list[float]] = defaultdict(list)
    for e in evs:
        if e.other in own:
            k = bisect_left(ends[e.other], e.start_tick)
            if k < len(own[e.other]):
                f = own[e.other][k]
                pairs[(e.method.label, f.method.label)].append(f.i_passive)
    minutes = robots * res.summary.duration_s / 60.0
    return {"key": (rule, selector, robots), "seed": seed, "per": dict(per), "pairs": dict(pairs),
            "decisions": len(evs) / minutes, "delivered": res.summary.pucks_delivered}


def _q(xs: np.ndarray, q: float) -> float:
    return float(np.quantile(xs, q)) if xs.size else float("nan")


def reduce(results: list[dict]) -> tuple[list[dict], list[dict]]:
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in results:
        groups[r["key"]].append(r)
    ev_rows, pair_rows = [], []
    for key in sorted(groups, key=lambda k: (list(RULES).index(k[0]), SELECTORS.index(k[1]), k[2])):
        trials = groups[key]
        decisions = float(np.mean([t["decisions"] for t in trials]))
        delivered = float(np.mean([t["delivered"] for t in trials]))
        total = sum(len(v) for t in trials for v in t["per"].values())
        for m in METHODS:
            rows = [x for t in trials for x in t["per"].get(m, [])]
            if not rows:
                continue
            a = np.array(rows)
            row = {"rule": key[0], "selector": key[1], "robots": key[2], "method": m,
                   "trials": len(trials), "events": len(rows), "share_of_events": len(rows) / total,
                   "decisions_per_robot_min": decisions, "delivered_mean": delivered,
                   "timeout_ended_share": float(a[:, 3].mean())}
            for j, name in ((0, "i_a"), (1, "i_p"), (2, "ei")):
                row.update({f"{name}_mean": float(a[:, j].mean()), f"{name}_median": _q(a[:, j], 0.5),
                            f"{name}_p10": _q(a[:, j], 0.1), f"{name}_p90": _q(a[:, j], 0.9)})
            ev_rows.append(row)
        for own in METHODS:
            for other in METHODS:
                ips = [x for t in trials for x in t["pairs"].get((own, other), [])]
                if ips:
                    pair_rows.append({"rule": key[0], "selector": key[1], "robots": key[2],
                                      "own_method": own, "partner_method": other, "pairs": len(ips),
                                      "partner_i_p_mean": float(np.mean(ips)),
                                      "partner_i_p_median": _q(np.array(ips), 0.5)})
    return ev_rows, pair_rows


def write(rows: list[dict], path: Path) -> None:
    if not rows:
        path.write_text("")
        return
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def markdown(ev_rows: list[dict], pair_rows: list[dict]) -> str:
    out = ["| rule | selector | robots | method | events (share) | decisions / robot-min | "
           "pucks | ended by timeout | I_a s: median (p10-p90), mean | I_p s: median (p10-p90), mean | "
           "EI: median (p10-p90), mean |", "| --- | --- | ---: | --- | ---: | ---: | ---: | ---: | --- | --- | --- |"]
    for r in ev_rows:
        def d(n, f=".1f"):
            return (f"{r[n + '_median']:{f}} ({r[n + '_p10']:{f}}-{r[n + '_p90']:{f}}), "
                    f"{r[n + '_mean']:{f}}")
        out.append(f"| {r['rule']} | {r['selector']} | {r['robots']} | {r['method']} | "
                   f"{r['events']} ({r['share_of_events']:.2f}) | {r['decisions_per_robot_min']:.2f} | "
                   f"{r['delivered_mean']:.1f} | {r['timeout_ended_share']:.2f} | {d('i_a')} | "
                   f"{d('i_p')} | {d('ei', '.2f')} |")
    out += ["", "| rule | selector | robots | own method | partner's method | pairs | "
            "partner's next I_p s: mean, median |", "| --- | --- | ---: | --- | --- | ---: | --- |"]
    for r in pair_rows:
        out.append(f"| {r['rule']} | {r['selector']} | {r['robots']} | {r['own_method']} | "
                   f"{r['partner_method']} | {r['pairs']} | {r['partner_i_p_mean']:.1f}, "
                   f"{r['partner_i_p_median']:.1f} |")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="15,39")
    ap.add_argument("--seeds", default="0-4")
    ap.add_argument("--duration", type=float, default=1200.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    try:
        sizes = [int(x) for x in args.sizes.split(",")]
        seeds = parse_seeds(args.seeds)
    except ValueError:
        print("mechanism.py: --sizes is N,N,... and --seeds S-S,S,...", file=sys.stderr)
        return 2
    jobs = [(rule, sel, n, s, args.duration) for rule in RULES for sel in SELECTORS
            for n in sizes for s in seeds if rule != "timeout+clear" or sel == "ei"]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(one_trial, jobs, chunksize=1))
    ev_rows, pair_rows = reduce(results)
    args.out.mkdir(parents=True, exist_ok=True)
    write(ev_rows, args.out / "events.csv")
    write(pair_rows, args.out / "partner.csv")
    print(markdown(ev_rows, pair_rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
