"""``ei-forage analyze``: the Figure-2 statistics, plots and report of one or more sweeps
(:mod:`ei_sim.experiments.analyze`)."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from ei_coordination.config import ConfigError

from ei_sim.experiments.analyze import analyze_dirs

# ------------------------------------------------------------------ the command


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dirs", nargs="+", metavar="DIR",
                   help="sweep output directory (or its results.csv); several are merged into one report")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="where report.md, points.csv and figures/ go (default: the DIR, if only one)")
    p.add_argument("--alpha", type=float, default=0.05, help="significance level of the tests (default 0.05)")
    p.add_argument("--plots", action=argparse.BooleanOptionalAction, default=True,
                   help="draw the Figure-2 plots (default on)")


def run(args: argparse.Namespace) -> int:
    from ei_sim.cli.usage import fail

    dirs = [Path(d) for d in args.dirs]
    if args.out is None and len(dirs) > 1:
        return fail("several DIRs are merged into one report: give --out DIR for it")
    out = Path(args.out) if args.out else (dirs[0].parent if dirs[0].suffix == ".csv" else dirs[0])
    parts = ["ei-forage", "analyze", *args.dirs]
    if args.out:
        parts += ["--out", args.out]
    if args.alpha != 0.05:
        parts += ["--alpha", repr(args.alpha)]
    if not args.plots:
        parts.append("--no-plots")
    try:
        res = analyze_dirs(dirs, out, command=shlex.join(parts), alpha=args.alpha, plots=args.plots)
    except ConfigError as e:
        return fail(str(e))
    except OSError as e:
        return fail(f"cannot write the report to {str(out)!r}: {e.strerror or e}")
    print(f"ei-forage analyze: {res.report} ({len(res.tests)} tests, {len(res.figures)} figure(s))",
          file=sys.stderr)
    return 0
