#!/usr/bin/env python3
"""Where a sweep's time goes besides the trials (issue 33, item 2): measured, not guessed.

Three parts, each printed with what it measured:

1. **A trial's fixed cost**, in one warm process: ``run_trial`` of one tick (0.1 s) for
   5 and 39 robots, the median of ``--repeat`` runs (config, world set-up, kernel
   dispatch, summary), beside one full trial of ``--duration`` seconds of the same size.
2. **The sweep machinery**, through the real ``run_sweep`` (spawned workers, futures,
   the CSV row appended and fsync'ed): two sweeps of one-tick trials, ``--small`` and
   ``--large`` of them, on ``--workers`` workers.  The wall time less the trials' own
   times (summed per worker) gives, from the two sizes, the cost per trial (slope) and the
   start-up and tail (intercept): worker spawn, imports, the numba cache.
3. **Writing a row**: ``ResultsWriter.append`` (one row, flush, fsync) ``--repeat`` times.

    python scripts/bench_sweep_overhead.py                # about a minute
    python scripts/bench_sweep_overhead.py --workers 2 --large 400
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from ei_coordination.config import from_mapping
from ei_sim.experiments.spec import parse_spec
from ei_sim.experiments.sweep import ResultsWriter, run_sweep
from ei_sim.world.runner import run_trial

from bench_sweep import loadavg  # scripts/ is on the path of a script run from it


def fixed_cost(robots: int, repeat: int, duration: float) -> tuple[float, float]:
    cfg = from_mapping({"robots": robots, "duration_s": 0.1, "checkpoints_s": [0.1]})
    run_trial(cfg, 0)  # kernels loaded
    times = []
    for seed in range(repeat):
        t0 = time.perf_counter()
        run_trial(cfg, seed)
        times.append(time.perf_counter() - t0)
    full = from_mapping({"robots": robots, "duration_s": duration,
                                         "checkpoints_s": [duration]})
    t0 = time.perf_counter()
    run_trial(full, 0)
    return statistics.median(times), time.perf_counter() - t0


def sweep_wall(trials: int, workers: int) -> tuple[float, float]:
    """(wall, sum of the trials' own times) of a sweep of one-tick 5-robot trials."""
    spec = parse_spec(f'name = "overhead"\nrobots = [5]\ntrials = {trials}\nduration_s = 0.1\n'
                      'checkpoints_s = [0.1]\n\n[[grid]]\ncosts = ["none"]\nselectors = ["ei"]\n', source="bench")
    with tempfile.TemporaryDirectory(prefix="ei_overhead_") as tmp:
        t0 = time.perf_counter()
        run = run_sweep(spec, Path(tmp) / "out", workers=workers, progress=False, note=lambda m: None)
        wall = time.perf_counter() - t0
    return wall, sum(s for _, s in run.walls)


def row_cost(repeat: int) -> float:
    with tempfile.TemporaryDirectory(prefix="ei_rows_") as tmp:
        with ResultsWriter(Path(tmp) / "r.csv", ["a"] * 40, write_header=True) as w:
            row = [f"{i * 1.2345:.6f}" for i in range(40)]
            t0 = time.perf_counter()
            for _ in range(repeat):
                w.append(row)
            return (time.perf_counter() - t0) / repeat


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=50)
    ap.add_argument("--duration", type=float, default=1200.0, help="the full trial's length (s)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--small", type=int, default=40)
    ap.add_argument("--large", type=int, default=240)
    args = ap.parse_args(argv)
    if min(args.repeat, args.workers, args.small) < 1 or args.large <= args.small:
        print("bench_sweep_overhead: error: counts must be positive and --large > --small",
              file=sys.stderr)
        return 2
    print(f"bench_sweep_overhead: load average before: {loadavg()}")
    for n in (5, 39):
        one, full = fixed_cost(n, args.repeat, args.duration)
        print(f"  trial fixed cost, {n} robots: {one * 1e3:.1f} ms (median of {args.repeat} one-tick "
              f"trials); a {args.duration:g} s trial {full:.2f} s: {100 * one / full:.2f} % of it")
    (ws, bs), (wl, bl) = (sweep_wall(k, args.workers) for k in (args.small, args.large))
    per = ((wl - bl / args.workers) - (ws - bs / args.workers)) / (args.large - args.small)
    fixed = (ws - bs / args.workers) - per * args.small
    print(f"  sweep, {args.workers} worker(s): {args.small} one-tick trials {ws:.2f} s wall "
          f"(trials' own {bs:.2f} s), {args.large}: {wl:.2f} s (trials' own {bl:.2f} s)")
    print(f"  sweep machinery: {per * 1e3:.1f} ms a trial of wall beyond the trial itself; "
          f"start-up and tail {fixed:.2f} s a sweep")
    print(f"  one CSV row appended, flushed, fsync'ed: {row_cost(args.repeat) * 1e3:.2f} ms")
    print(f"load average after: {loadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
