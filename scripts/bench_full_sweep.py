#!/usr/bin/env python3
"""Benchmark: the full Figure-2 sweep (fig2a + fig2b + fig2c, 2160 trials), measured.

Runs the three shipped presets one after the other through the real sweep machinery
(``run_sweep``: worker processes, CSV appends, fsync) into a temporary directory, and
prints each preset's wall time and the total against the 15-minute target.  With
``--compare DIR`` (default ``docs/results``) it then checks that every result row equals
the committed ``DIR/<preset>/results.csv`` (compared as sets of rows: workers finish
trials in any order), which is how a speed change shows it changed no result.

    python scripts/bench_full_sweep.py                  # 2 workers, about 13 minutes here
    python scripts/bench_full_sweep.py --workers 1 --presets fig2c

The machine's load average is printed before and after: other work on a shared machine
lengthens every figure here.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import tempfile
import time
from pathlib import Path

from ei_sim.experiments.spec import load_spec
from ei_sim.experiments.sweep import RESULTS, read_table, run_sweep

from bench_sweep import loadavg  # scripts/ is on the path of a script run from it

PRESETS = ("fig2a", "fig2b", "fig2c")
TARGET_S = 10 * 60  # issue 33 (issue 23 had 15 min for 2,160 trials)


def rows_equal(new, committed) -> tuple[bool, list[str]]:
    """Whether today's rows equal the committed ones (as sets) on every committed column,
    and the columns today's rows add: a config field added since the rows were made, at
    the default that reproduces them, is one more column, not a difference (what
    scripts/check_results.py compares too)."""
    from ei_coordination.config import HASH_NEUTRAL
    from ei_sim.experiments.sweep import cell

    added = [c for c in new.header if c not in committed.header]
    if any(c not in new.header for c in committed.header) or any(
            c not in HASH_NEUTRAL or {r[i] for r in new.rows} != {cell(HASH_NEUTRAL[c])}
            for c, i in ((c, new.header.index(c)) for c in added)):
        return False, added
    at = [new.header.index(c) for c in committed.header]
    mine = sorted([row[i] for i in at] for row in new.rows)
    return mine == sorted(committed.rows), added


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--presets", default=",".join(PRESETS), help="default %(default)s")
    ap.add_argument("--keep", default="", metavar="DIR",
                    help="write each preset's results to DIR/<preset> (kept) instead of a "
                         "temporary directory")
    ap.add_argument("--compare", default="docs/results", metavar="DIR",
                    help="committed results to compare the rows with ('' to skip)")
    args = ap.parse_args(argv)
    presets = [p for p in args.presets.split(",") if p]

    print(f"bench_full_sweep: {', '.join(presets)} with {args.workers} worker(s); "
          f"load average before: {loadavg()}")
    total_s, total_trials, same = 0.0, 0, True
    with tempfile.TemporaryDirectory(prefix="bench_full_sweep_") as tmp:
        for name in presets:
            spec = load_spec(name)
            out = Path(args.keep or tmp) / name
            t0 = time.perf_counter()
            run = run_sweep(spec, out, workers=args.workers, progress=False, note=lambda m: None,
                            command=shlex.join(["python", "scripts/bench_full_sweep.py", *sys.argv[1:]]))
            wall = time.perf_counter() - t0
            total_s += wall
            total_trials += run.ran
            line = f"  {name}: {run.ran} trials in {wall:.1f} s ({run.ran / wall:.2f} trials/s)"
            if args.compare:
                ref = Path(args.compare) / name / RESULTS
                if ref.exists():
                    equal, added = rows_equal(read_table(out / RESULTS), read_table(ref))
                    same &= equal
                    line += f"; rows equal to {ref}: {'yes' if equal else 'NO'}"
                    if added:  # a config field added since, at its neutral default
                        line += f" (today's rows add the column(s) {', '.join(added)})"
                else:
                    line += f"; no {ref} to compare with"
            print(line, flush=True)
    verdict = "under" if total_s < TARGET_S else "OVER"
    print(f"total: {total_trials} trials in {total_s:.1f} s = {total_s / 60:.1f} min wall "
          f"({verdict} the {TARGET_S // 60}-minute target); load average after: {loadavg()}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
