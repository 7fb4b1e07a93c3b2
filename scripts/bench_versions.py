#!/usr/bin/env python3
"""Benchmark: the same headless trial on two or more source trees, interleaved.

For a before/after claim ("the restructure is no slower"): each tree (a checkout's root,
e.g. ``git worktree add /tmp/before HEAD~1``) runs the trial in a subprocess of its own,
with its ``src/*`` first on ``PYTHONPATH`` (ahead of the editable install), in rounds
that alternate the trees so that each sees the same machine.  A warm-up trial loads or
compiles the kernels first.  Prints each round's wall time of the trial and its events
digest (which must agree between trees for a change that keeps results), then the best.

Run: ``.venv/bin/python scripts/bench_versions.py /tmp/before . [--robots 39]
[--duration 1200] [--rounds 3]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

CHILD = """
import sys, time
from dataclasses import replace
from ei_coordination.config import TrialConfig, world_config
from ei_sim.world.runner import run_trial
robots, duration, selector, world = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3], sys.argv[4]
base = world_config(world, TrialConfig())
cfg = replace(base, robots=robots, selector=selector, duration_s=duration,
              checkpoints_s=(duration,)).validate()
run_trial(replace(cfg, duration_s=10.0, checkpoints_s=(10.0,)).validate(), 1)  # warm-up
t0 = time.perf_counter()
r = run_trial(cfg, 1)
print(f"{time.perf_counter() - t0:.4f} {r.summary.events_digest[:16]}")
"""


def run(tree: Path, args) -> tuple[float, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(str(tree / "src" / p)
                                        for p in ("ei_msgs_py", "ei_ros", "ei_coordination", "ei_sim"))
    out = subprocess.run([sys.executable, "-c", CHILD, str(args.robots), str(args.duration),
                          args.selector, args.world], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    return float(out[0]), out[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="+", type=Path)
    ap.add_argument("--robots", type=int, default=39)
    ap.add_argument("--duration", type=float, default=1200.0)
    ap.add_argument("--selector", default="ei")
    ap.add_argument("--world", default="teambots")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    trees = [t.resolve() for t in args.trees]
    times: dict[Path, list[float]] = {t: [] for t in trees}
    for k in range(args.rounds):
        for t in trees:
            s, digest = run(t, args)
            times[t].append(s)
            print(f"round {k + 1}  {t}  {s:.3f} s  events {digest}", flush=True)
    for t in trees:
        print(f"best  {t}  {min(times[t]):.3f} s  ({args.robots} robots, {args.duration:g} s, "
              f"{args.selector}, {args.world})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
