#!/usr/bin/env python3
"""Diagnostic: how many atomic reference-count operations numba's compiled code makes
per tick of a headless trial, by call site.

numba reference-counts arrays (``NRT_incref`` / ``NRT_decref``, each an atomic,
lock-prefixed instruction).  An array argument of an inlined per-robot function whose
last use is inside a branch costs one increment and one decrement on every call, so a
per-robot loop can make thousands a tick without a line of code showing it (README,
Extending).  This script counts them: it wraps the atomic add and subtract of numba's
runtime with a counter (numba's own NRT module, built when the first kernel compiles or
loads, so this must run before anything else touches numba), runs a trial's ticks
step by step as ``HeadlessLoop.tick`` does, and prints the counts per tick for each
compiled call.  The counts are exact and do not depend on the machine's load.

Run: ``.venv/bin/python scripts/count_refcounts.py [--robots N] [--ticks T]``.
"""

from __future__ import annotations

import argparse
import ctypes

import numba.core.runtime.nrtdynmod as nrtdynmod
from llvmlite import ir

_COUNTS = (ctypes.c_int64 * 2)()  # increments, decrements


def _counting(define):
    """Wrap numba's definition of its atomic add / subtract with a non-atomic counter."""
    def define_counted(module, op, ordering):
        atomic = define(module, op, ordering)
        fn = ir.Function(module, atomic.function_type, name=f"counted_atomic_{op}")
        b = ir.IRBuilder(fn.append_basic_block())
        i64 = ir.IntType(64)
        slot = ctypes.addressof(_COUNTS) + (0 if op == "add" else 8)
        ptr = b.inttoptr(ir.Constant(i64, slot), i64.as_pointer())
        b.store(b.add(b.load(ptr), ir.Constant(i64, 1)), ptr)
        b.ret(b.call(atomic, list(fn.args)))
        return fn
    return define_counted


nrtdynmod._define_atomic_inc_dec = _counting(nrtdynmod._define_atomic_inc_dec)

from ei_coordination.config import TrialConfig  # noqa: E402  (after the patch, on purpose)
from ei_coordination.controller import KERNEL_DRAWS  # noqa: E402
from ei_sim.world import runner  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, default=39)
    ap.add_argument("--selector", default="ei")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--warmup", type=int, default=100, help="ticks before counting")
    ap.add_argument("--ticks", type=int, default=1000, help="ticks counted")
    args = ap.parse_args()
    cfg = TrialConfig(robots=args.robots, selector=args.selector, duration_s=1200.0)
    world, sensors, ctrl, batch = runner.build(cfg, args.seed)
    loop = runner.HeadlessLoop(world, sensors, ctrl, batch)
    for _ in range(args.warmup):
        loop.tick()

    counts: dict[str, list[int]] = {}

    def counted(site: str, call, *a):
        inc, dec = _COUNTS[0], _COUNTS[1]
        out = call(*a)
        c = counts.setdefault(site, [0, 0])
        c[0] += _COUNTS[0] - inc
        c[1] += _COUNTS[1] - dec
        return out

    w, rb, cmd = world, batch, loop.command
    starts = 0
    for _ in range(args.ticks):  # HeadlessLoop.tick, call by call
        counted("streams.ensure", rb.streams.ensure, KERNEL_DRAWS)
        n = counted("headless kernel", runner._sense_and_perceive, w.tick, *loop._args)
        if n:
            starts += n
            counted("handle_events (Python)", ctrl.handle_events, w.tick, w.robot_pose, w.fuel, rb, n)
            counted("command kernel", ctrl.command, w.robot_pose, w.fuel, rb, cmd,
                    rb.perception.starts[:n])
        counted("world.step", w.step, cmd)
    print(f"{args.robots} robots, selector {args.selector}, seed {args.seed}: ticks "
          f"{args.warmup}-{args.warmup + args.ticks}, {starts / args.ticks:.2f} conflicts "
          f"begin per tick")
    print(f"  {'call':24s} {'increfs/tick':>13s} {'decrefs/tick':>13s}")
    for site, (inc, dec) in counts.items():
        print(f"  {site:24s} {inc / args.ticks:13.1f} {dec / args.ticks:13.1f}")


if __name__ == "__main__":
    main()
