#!/usr/bin/env python3
"""How fast ``ei-forage report`` reads a bag, against mcap's own reader on the same file.

The bar (issue 5): the report on a 39-robot, 20-minute bag within a small multiple of
the time ``mcap.reader`` needs just to iterate the file's messages.  Recording such a
bag through the ROS graph takes minutes, so by default the bag is made from a headless
trial encoded with the project's codecs, message for message what the recorder writes
(``tests/support/bagmaker.py``); ``--bag`` measures an existing bag instead (e.g. one from
``ei-forage launch --record``).

Printed, each timed once on a warm page cache (the bag was just written, or is read
once first with ``--bag``):

1. mcap: ``mcap.reader.make_reader(f).iter_messages()``, every message, log-time order
   (what any reader of the file pays at least);
2. ei_msgs_py: ``open_bag(path).iter_messages()``, the raw iteration the report uses;
3. summary: ``bagsummary.read_run`` + ``recompute_summary`` (everything the summary
   and the pictures need, read in one pass);
4. report: ``ei-forage report --no-plots`` (3 + writing summary.json), in-process;
5. report + pictures: ``ei-forage report`` with its default pictures.

Usage::

    python scripts/bench_report.py                 # make the 39-robot 1200 s bag, measure
    python scripts/bench_report.py --bag run.mcap  # measure an existing bag
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _timed(fn):
    t = time.perf_counter()
    value = fn()
    return time.perf_counter() - t, value


def mcap_iterate(path: Path) -> int:
    from mcap.reader import make_reader

    n = 0
    with open(path, "rb") as f:
        for _ in make_reader(f).iter_messages():
            n += 1
    return n


def ours_iterate(path: Path) -> int:
    from ei_msgs_py.bag import open_bag

    n = 0
    for _ in open_bag(path).iter_messages():
        n += 1
    return n


def summary_only(path: Path):
    from ei_sim.bags.summary import read_run, recompute_summary

    return recompute_summary(read_run(path))


def report_cli(path: Path, out: Path, plots: bool) -> int:
    from ei_sim.cli.main import main

    argv = ["report", str(path), "--out", str(out), "--json"] + ([] if plots else ["--no-plots"])
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return main(argv)


def make_bag(path: Path, robots: int, duration: float, selector: str, cost: str,
             seed: int) -> dict:
    sys.path.insert(0, str(ROOT / "tests"))
    from support.bagmaker import make_bag as make

    from ei_coordination.config import TrialConfig

    base = TrialConfig()
    cfg = replace(base, robots=robots, duration_s=duration, selector=selector,
                  cost=replace(base.cost, scenario=cost)).validate()
    return make(path, cfg, seed, chunk_size=768 * 1024)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bag", type=Path, default=None, help="measure this bag instead of making one")
    p.add_argument("--robots", type=int, default=39)
    p.add_argument("--duration", type=float, default=1200.0, help="sim seconds (default 1200)")
    p.add_argument("--selector", default="ei")
    p.add_argument("--cost", default="none")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--keep", type=Path, default=None, help="keep the made bag at this path")
    args = p.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="bench_report_"))
    try:
        if args.bag is None:
            bag = args.keep or tmp / "bench.mcap"
            print(f"making the bag: {args.robots} robots, {args.duration:g} s, selector "
                  f"{args.selector}, cost {args.cost}, seed {args.seed} (headless trial "
                  "encoded with the codecs) ...", flush=True)
            t, _ = _timed(lambda: make_bag(bag, args.robots, args.duration, args.selector,
                                           args.cost, args.seed))
            print(f"  made in {t:.1f} s")
        else:
            bag = args.bag
            mcap_iterate(bag)  # warm the page cache
        size = os.path.getsize(bag) / 1e6
        print(f"bag: {bag} ({size:.0f} MB)")
        t_mcap, n = _timed(lambda: mcap_iterate(bag))
        print(f"mcap reader, iterate all:       {t_mcap:7.2f} s  {n} messages "
              f"({t_mcap / n * 1e6:.1f} us/message)")
        t_ours, n2 = _timed(lambda: ours_iterate(bag))
        assert n2 == n
        print(f"ei_msgs_py reader, iterate all: {t_ours:7.2f} s  x{t_ours / t_mcap:.2f}")
        t_sum, summary = _timed(lambda: summary_only(bag))
        print(f"bag -> summary + time series:   {t_sum:7.2f} s  x{t_sum / t_mcap:.2f}")
        t_rep, code = _timed(lambda: report_cli(bag, tmp / "report", plots=False))
        assert code == 0
        print(f"ei-forage report --no-plots:    {t_rep:7.2f} s  x{t_rep / t_mcap:.2f}")
        t_all, code = _timed(lambda: report_cli(bag, tmp / "report_plots", plots=True))
        assert code == 0
        pictures = len(list((tmp / "report_plots").glob("*.png")))
        print(f"ei-forage report (+{pictures} PNGs):    {t_all:7.2f} s  x{t_all / t_mcap:.2f}")
        print(f"summary: {summary.pucks_delivered} pucks delivered, {summary.conflicts} "
              f"conflicts, fuel {summary.fuel_spent}")
    finally:
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
