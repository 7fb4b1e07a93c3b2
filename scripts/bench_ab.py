#!/usr/bin/env python3
"""Before and after, in alternating rounds: the wall time of one command run against two
source trees of this project (e.g. a worktree of the last commit before a change, and
this one), with the same virtual environment.

Each round runs the command once with the *before* tree's packages first on
``PYTHONPATH`` and once with the *after* tree's (the order alternating from round to
round), so that both see the same machine; it prints every round and the best and median
of each.  A warm-up run of each side first loads (or compiles) its numba kernels, whose
cache lives in each tree's own ``__pycache__``.  The command's output must be the same on
both sides unless ``--differ`` says it may not be (a change of behaviour).

Run: ``.venv/bin/python scripts/bench_ab.py --before /tmp/old --after . --rounds 5 --
ei-forage sim --robots 39 --selector ei --duration 1200 --seed 1``
(``ei-forage ARGS`` runs ``python -m ei_sim.cli.main ARGS``; any other command is run as
given, e.g. ``python scripts/bench_ros.py ...``.)
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

PACKAGES = ("ei_msgs_py", "ei_coordination", "ei_sim", "ei_ros")


def pythonpath(tree: Path) -> str:
    src = tree.resolve() / "src"
    return os.pathsep.join([str(src / p) for p in PACKAGES] + [str(src / "ei_foraging")])


def command(args: list[str]) -> list[str]:
    if args and args[0] == "ei-forage":
        return [sys.executable, "-m", "ei_sim.cli.main", *args[1:]]
    if args and args[0] == "python":
        return [sys.executable, *args[1:]]
    return args


def run(tree: Path, cmd: list[str]) -> tuple[float, str]:
    env = dict(os.environ, PYTHONPATH=pythonpath(tree))
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=tree)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"bench_ab.py: {' '.join(cmd)} failed in {tree} (exit {p.returncode}): "
                         f"{p.stderr.strip().splitlines()[-1] if p.stderr.strip() else ''}")
    return wall, p.stdout


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, required=True, help="the source tree before the change")
    ap.add_argument("--after", type=Path, default=Path("."), help="the source tree after it (default .)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--differ", action="store_true", help="the two outputs may differ")
    ap.add_argument("cmd", nargs=argparse.REMAINDER)
    args = ap.parse_args()
    cmd = command([a for a in args.cmd if a != "--"] if args.cmd[:1] == ["--"] else args.cmd)
    if not cmd or args.rounds < 1:
        print("bench_ab.py: give --rounds >= 1 and a command after --", file=sys.stderr)
        return 2
    for tree in (args.before, args.after):
        if not (tree / "src" / "ei_sim").is_dir():
            print(f"bench_ab.py: {tree} is not a source tree of this project", file=sys.stderr)
            return 2
    sides = {"before": args.before, "after": args.after}
    outs = {k: run(t, cmd)[1] for k, t in sides.items()}  # warm-up: the kernels
    if not args.differ and outs["before"] != outs["after"]:
        print("bench_ab.py: the outputs differ (a change of behaviour; --differ to time it anyway)",
              file=sys.stderr)
        return 1
    times: dict[str, list[float]] = {k: [] for k in sides}
    for r in range(args.rounds):
        order = list(sides) if r % 2 == 0 else list(sides)[::-1]
        for k in order:
            times[k].append(run(sides[k], cmd)[0])
        print(f"round {r + 1}: before {times['before'][-1]:.3f} s, after {times['after'][-1]:.3f} s",
              flush=True)
    for k in sides:
        print(f"{k}: best {min(times[k]):.3f} s, median {statistics.median(times[k]):.3f} s "
              f"({args.rounds} rounds)")
    ratio = statistics.median(times["after"]) / statistics.median(times["before"])
    print(f"after / before (medians): {ratio:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
