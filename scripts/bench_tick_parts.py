#!/usr/bin/env python3
"""Benchmark: where one headless tick goes, part by part, and what a call into numba costs.

Runs ``--ticks`` ticks of a trial (the default world, ``--robots N``, ``--selector``) with
each part of ``HeadlessLoop.tick`` and the TeamBots world's ``step`` wrapped in a timer:
the sense-and-perceive kernel, the conflicts' Python (``Controller.handle_events`` and
``command``), the world's compiled steps before and after pymunk (``_before_step``,
``_after_step``), pymunk's batch calls and ``Space.step``; "the rest" is the tick's wall
minus those parts (the random draws, the loop's own Python, the timers).  Each wrapper
adds about 0.1-0.2 us to its part.  Then, for each of the three compiled kernels, an empty
``@njit`` function handed the very arguments the kernel got: what the call itself costs
(numba types and unboxes every array of the nested argument tuples on each call), beside
the number of arrays and scalars in them.

Run: ``.venv/bin/python scripts/bench_tick_parts.py [--robots 5 39] [--ticks 6000]``
(docs/benchmarks.md, "Where a 5-robot trial's time goes").
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import pymunk.batch as pbatch
from ei_coordination.config import world_config
from ei_sim.world import runner, teambots
from numba import njit

PARTS = ("sense and perceive", "conflicts (Python)", "_before_step", "pymunk set bodies",
         "pymunk Space.step", "pymunk get bodies", "_after_step")


@njit
def _empty(*args):
    return 0


def leaves(x) -> int:
    """Arrays and scalars in a nested tuple."""
    return sum(leaves(y) for y in x) if isinstance(x, tuple) else 1


def timed(fn, spent: dict, part: str, calls: dict | None = None):
    """``fn`` with its time added to ``spent[part]`` (and its first arguments kept)."""
    clock = time.perf_counter_ns

    def wrapper(*args):
        if calls is not None and part not in calls:
            calls[part] = args
        t = clock()
        try:
            return fn(*args)
        finally:
            spent[part] += clock() - t
    return wrapper


def measure(robots: int, ticks: int, selector: str, seed: int) -> tuple[dict, dict, float]:
    """(ns spent per part, the kernels' first arguments, the ticks' wall in ns)."""
    cfg = replace(world_config("teambots"), robots=robots, selector=selector,
                  duration_s=ticks * world_config("teambots").world.dt)
    runner.run_trial(replace(cfg, duration_s=10.0), seed)  # load the compiled kernels
    spent = dict.fromkeys(PARTS, 0)
    calls: dict = {}
    saved = [(runner, "_sense_and_perceive"), (teambots, "_before_step"), (teambots, "_after_step"),
             (pbatch, "set_space_bodies"), (pbatch, "get_space_bodies")]
    originals = [getattr(mod, name) for mod, name in saved]
    # built first: the loop and the world order their kernels' arguments by the kernels'
    # signatures, which the timers do not have
    world, sensors, ctrl, batch = runner.build(cfg, seed)
    loop = runner.HeadlessLoop(world, sensors, ctrl, batch)
    try:
        runner._sense_and_perceive = timed(originals[0], spent, PARTS[0], calls)
        teambots._before_step = timed(originals[1], spent, PARTS[2], calls)
        teambots._after_step = timed(originals[2], spent, PARTS[6], calls)
        pbatch.set_space_bodies = timed(originals[3], spent, PARTS[3])
        pbatch.get_space_bodies = timed(originals[4], spent, PARTS[5])
        world.space.step = timed(world.space.step, spent, PARTS[4])
        events, command = ctrl.handle_events, ctrl.command
        ctrl.handle_events = timed(events, spent, PARTS[1])
        ctrl.command = timed(command, spent, PARTS[1])
        t = time.perf_counter_ns()
        for _ in range(ticks):
            loop.tick()
        wall = time.perf_counter_ns() - t
    finally:
        for (mod, name), fn in zip(saved, originals):
            setattr(mod, name, fn)
    return spent, calls, wall


def call_cost(args: tuple, repeat: int = 5, n: int = 2000) -> float:
    """Best us per call of the empty kernel on ``args``."""
    _empty(*args)
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter_ns()
        for _ in range(n):
            _empty(*args)
        best = min(best, (time.perf_counter_ns() - t) / n / 1e3)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, nargs="+", default=[5, 39])
    ap.add_argument("--ticks", type=int, default=6000)
    ap.add_argument("--selector", default="ei")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    if args.ticks < 1 or any(n < 1 for n in args.robots):
        ap.error("--ticks and --robots must be at least 1")
    for n in args.robots:
        spent, calls, wall = measure(n, args.ticks, args.selector, args.seed)
        print(f"{n} robots, {args.ticks} ticks: {wall / args.ticks / 1e3:.1f} us a tick")
        for part in PARTS:
            print(f"  {part:22s} {spent[part] / args.ticks / 1e3:7.1f} us")
        print(f"  {'the rest':22s} {(wall - sum(spent.values())) / args.ticks / 1e3:7.1f} us")
        for part in (PARTS[0], PARTS[2], PARTS[6]):
            if part in calls:
                print(f"  a call into {part}'s arguments, the empty kernel: "
                      f"{call_cost(calls[part]):.2f} us ({leaves(calls[part])} arrays and scalars)")


if __name__ == "__main__":
    main()
