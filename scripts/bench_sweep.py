#!/usr/bin/env python3
"""Measure sweep throughput with 1 and 2 local workers on a representative subset.

The full Figure 2 sweep (fig2a + fig2b + fig2c, 30 trials a point) is 2160 trials of
20 simulated minutes; the target is under 15 minutes wall on 2 cores, with
near-linear speed-up from 1 to 2 workers.  Running it takes too long to be a
benchmark, so this script runs a subset that keeps what drives a trial's cost -
every group size, and selectors/cost scenarios of each kind (EI's learning, ACIM's
thresholds, a fixed method, fuel accounting) - at the full trial length, through the
real sweep machinery (``run_sweep``: spawned worker processes, CSV appends, fsync).

It prints what it measured: wall time, trials/s, speed-up and per-group-size trial
times.  The only extrapolation, the full-sweep wall time, is printed on its own line
labelled ESTIMATE with its formula; nothing else is inferred.  The machine's load
average is printed before and after, because on a shared machine other work skews
every number here.

    python scripts/bench_sweep.py                 # 6 sizes x 4 kinds x 1 seed, 1200 s trials
    python scripts/bench_sweep.py --seeds 2 --workers 1,2 --json bench.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from ei_sim.experiments.spec import load_spec, parse_spec
from ei_sim.experiments.sweep import RESULTS, default_workers, read_table, run_sweep

#: (cost scenario, selector) pairs of the subset: one of each kind of trial.
DEFAULT_KINDS = ("none:ei", "none:repel", "known:acim-nofuel", "unknown:acim")
FULL = ("fig2a", "fig2b", "fig2c")


def subset_spec(sizes: list[int], kinds: list[str], seeds: int, duration: float):
    blocks = []
    for kind in kinds:
        cost, _, selector = kind.partition(":")
        blocks.append(f'[[grid]]\ncosts = ["{cost}"]\nselectors = ["{selector}"]\n')
    cps = [c for c in (600.0, 1200.0) if c <= duration] or [duration]
    text = (f'name = "bench"\nrobots = {sizes}\ntrials = {seeds}\nduration_s = {duration}\n'
            f"checkpoints_s = {cps}\n\n" + "\n".join(blocks))
    return parse_spec(text, source="bench")


def _explain(header: list[str], rows: dict[int, list], counts: list[int]) -> None:
    """Which trials and columns differ (a determinism failure, or code that changed
    between the runs: the workers import the source afresh for each worker count)."""
    key_cols = [header.index(c) for c in ("robots", "selector", "cost.scenario", "seed")]
    ref = {tuple(r[i] for i in key_cols): r for r in rows[counts[0]]}
    for w in counts[1:]:
        for r in rows[w]:
            k = tuple(r[i] for i in key_cols)
            a = ref.get(k)
            if a != r:
                diff = [h for h, x, y in zip(header, a or [], r) if x != y] if a else ["(missing)"]
                print(f"  differs with {w} workers: {'/'.join(k)}: {', '.join(diff)}")


def loadavg() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="3,5,15,25,35,39", help="group sizes (default: the paper's)")
    ap.add_argument("--kinds", default=",".join(DEFAULT_KINDS),
                    help="cost:selector pairs (default %(default)s)")
    ap.add_argument("--seeds", type=int, default=1, help="seeds per point (default 1)")
    ap.add_argument("--duration", type=float, default=1200.0, help="trial length in s (default 1200)")
    ap.add_argument("--workers", default="1,2", help="worker counts to measure (default 1,2)")
    ap.add_argument("--json", default=None, metavar="FILE", help="also write the numbers as JSON")
    args = ap.parse_args(argv)

    sizes = [int(x) for x in args.sizes.split(",")]
    kinds = [k for k in args.kinds.split(",") if k]
    counts = [int(x) for x in args.workers.split(",")]
    spec = subset_spec(sizes, kinds, args.seeds, args.duration)
    print(f"bench_sweep: {len(spec)} trials ({len(sizes)} sizes x {len(kinds)} kinds x "
          f"{args.seeds} seed(s)), {args.duration:g} s each; cores available: {default_workers()}; "
          f"load average before: {loadavg()}")

    # Warm-up in this process: compiles (or loads) the numba kernels into their on-disk
    # cache, so that no measured worker pays a first-time compilation after a code change.
    from ei_coordination.config import TrialConfig
    from ei_sim.world.runner import run_trial

    t0 = time.perf_counter()
    run_trial(TrialConfig(robots=3, selector="ei", duration_s=5.0, checkpoints_s=(5.0,)), 0)
    print(f"warm-up (kernel cache) in this process: {time.perf_counter() - t0:.1f} s, not counted")

    results: dict[int, dict] = {}
    rows: dict[int, list] = {}
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        for w in counts:
            out = Path(tmp) / f"w{w}"
            t0 = time.perf_counter()
            run = run_sweep(spec, out, workers=w, progress=False, note=lambda m: None)
            wall = time.perf_counter() - t0  # includes spawning workers and their imports
            busy = sum(s for _, s in run.walls)
            by_size: dict[int, list[float]] = defaultdict(list)
            for t, s in run.walls:
                by_size[t.cfg.robots].append(s)
            results[w] = {"workers": w, "trials": run.ran, "failed": run.failed, "wall_s": wall,
                          "trials_per_s": run.ran / wall, "trial_s_sum": busy,
                          "trial_s_by_size": {r: sum(v) / len(v) for r, v in sorted(by_size.items())}}
            table = read_table(out / RESULTS)
            header, rows[w] = table.header, sorted(table.rows)
            print(f"  {w} worker(s): {run.ran} trials in {wall:.1f} s wall = {run.ran / wall:.3f} trials/s"
                  f" (sum of per-trial times {busy:.1f} s; wall - sum/{w} = {wall - busy / w:.1f} s of "
                  f"start-up, tail and I/O; failed {run.failed})")
    print(f"load average after: {loadavg()}")

    base = results[counts[0]]
    print("\nmeasured mean seconds per trial, by group size "
          f"({counts[0]} worker(s)):")
    for r, s in base["trial_s_by_size"].items():
        print(f"  {r:3d} robots: {s:6.2f} s")
    for w in counts[1:]:
        sp = results[w]["trials_per_s"] / base["trials_per_s"]
        results[w]["speedup"] = sp
        print(f"speed-up {counts[0]} -> {w} workers (measured trials/s ratio): {sp:.2f}x "
              f"(efficiency {sp / (w / counts[0]):.0%})")
    same = all(rows[w] == rows[counts[0]] for w in counts)
    print(f"rows identical across worker counts: {'yes' if same else 'NO'}")
    if not same:
        _explain(header, rows, counts)

    # The one extrapolation, labelled as such.
    full = [load_spec(n) for n in FULL]
    n_by_size: dict[int, int] = defaultdict(int)
    for s in full:
        for p in s.points:
            n_by_size[p.robots] += len(s.seeds)
    per_size = base["trial_s_by_size"]
    if set(n_by_size) <= set(per_size) and args.duration == 1200.0:
        w = counts[-1]
        serial = sum(n * per_size[r] for r, n in n_by_size.items())
        eff_rate = results[w]["trials_per_s"] / base["trials_per_s"] if w != counts[0] else 1.0
        est = serial / eff_rate
        print(f"\nESTIMATE (extrapolated, not measured): full fig2a+fig2b+fig2c = {sum(n_by_size.values())} "
              f"trials; sum over its trials of the measured mean trial time of their group size = "
              f"{serial:.0f} s serial; / measured speed-up {eff_rate:.2f} with {w} workers = "
              f"{est / 60:.1f} min wall (target < 15 min). Assumes the subset's selector mix is "
              "representative of each group size.")
        results["estimate_full_sweep_min"] = est / 60
    else:
        print("\n(no full-sweep estimate: it needs all the paper's group sizes at 1200 s)")
    if args.json:
        Path(args.json).write_text(json.dumps({"loadavg_after": loadavg(), "results": results},
                                              indent=2, default=str) + "\n")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
