#!/usr/bin/env python3
"""Benchmark: the anonymous matching of ``ei-forage game`` in one process, without the
events file, the solvers or the plots: the nine runs a game report makes (the run, and the
exploration sweep's four rates on two seeds) on a symmetric 3x3 game of the size a trial
gives, 100 agents x 8,000 rounds each, after one short run that loads (or compiles) the
kernels.  Prints a digest of every share and Q-value (and the seconds on stderr), so two trees can be
set side by side with ``scripts/bench_ab.py`` (which checks that the digests agree):
``.venv/bin/python scripts/bench_ab.py --before /tmp/old --after . -- python
$PWD/scripts/bench_matching.py`` (an absolute path: each side runs in its own tree).
"""

from __future__ import annotations

import hashlib
import sys
import time

import numpy as np

from ei_sim.experiments.game import matching as mt
from ei_sim.experiments.game.matrix import MatrixGame

GAME = MatrixGame.symmetric([[-1.2, -0.3, -0.8], [-0.5, -2.0, -0.1], [-0.9, -0.4, -1.5]])
RUNS = 9


def main() -> None:
    sd = np.full(GAME.shape, 0.3)
    mt.run_matching(GAME, mt.MatchingParams(rounds=10), 0, (sd, sd.T))
    digest = hashlib.sha256()
    t0 = time.perf_counter()
    for seed in range(RUNS):
        r = mt.run_matching(GAME, mt.MatchingParams(), seed, (sd, sd.T))
        for a in (r.row_shares, r.q_row):
            digest.update(np.ascontiguousarray(a).tobytes())
    seconds = time.perf_counter() - t0
    print(f"bench_matching: {RUNS} runs of 100 agents x 8000 rounds, digest "
          f"{digest.hexdigest()[:16]}")
    print(f"  {seconds:.3f} s", file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
