"""The kernels' warm-up (``python -m ei_sim.warmup``, the install's last step) in one
process and in two, from an empty cache, in alternating rounds (issue 33)::

    python scripts/bench_warmup.py --rounds 3

Each round runs ``--jobs 1`` and ``--jobs 2`` (the order alternating), each into a fresh
``NUMBA_CACHE_DIR``, then checks that cache: a third warm-up in one process must compile
nothing (two writers saving two signatures of one function at once can lose one; the
warm-up's last pass is what should make up for it).  It prints the wall and CPU seconds
and the functions each compiled; the medians at the end.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time

WARMUP = [sys.executable, "-m", "ei_sim.warmup"]
_COUNT = re.compile(r"\((\d+) functions compiled")


def _run(jobs: int, cache: str) -> tuple[float, float, int]:
    """(wall s, CPU s of the process and its children, functions compiled)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(WARMUP + ["--jobs", str(jobs)], capture_output=True, text=True,
                       env={**os.environ, "NUMBA_CACHE_DIR": cache})
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        sys.exit(f"bench_warmup: --jobs {jobs} failed: {r.stderr[-2000:]}")
    match = _COUNT.search(r.stderr.splitlines()[-1])
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return wall, cpu, int(match.group(1)) if match else -1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    walls: dict[int, list[float]] = {1: [], 2: []}
    for i in range(args.rounds):
        for jobs in ((1, 2) if i % 2 == 0 else (2, 1)):
            with tempfile.TemporaryDirectory(prefix="bench_warmup_") as cache:
                wall, cpu, n = _run(jobs, cache)
                _, _, again = _run(1, cache)
                walls[jobs].append(wall)
                print(f"round {i + 1} --jobs {jobs}: {wall:6.1f} s wall, {cpu:6.1f} CPU-s, "
                      f"{n} functions compiled; a warm-up after it compiled {again}", flush=True)
    for jobs, w in walls.items():
        print(f"--jobs {jobs}: median {statistics.median(w):.1f} s wall "
              f"({min(w):.1f}-{max(w):.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
