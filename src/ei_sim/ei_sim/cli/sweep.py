"""``ei-forage sweep``: run a declarative batch of trials (:mod:`ei_sim.experiments.sweep`), then
analyse it (:mod:`ei_sim.experiments.analyze`)."""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
from pathlib import Path

from ei_coordination.config import ConfigError

from ei_sim.experiments.spec import SweepSpec, load_spec, preset_names
from ei_sim.experiments.sweep import (
    CONNECT_TIMEOUT_S,
    FAILURES,
    RESULTS,
    SweepAborted,
    plan,
    run_sweep,
)

# ------------------------------------------------------------------ the command


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC",
                   help="sweep spec file (TOML or YAML), or a shipped preset: "
                        f"{', '.join(preset_names())} (docs/experiments.md)")
    p.add_argument("--workers", type=int, default=None, metavar="W",
                   help="worker processes (default: all cores); with --scheduler local, Dask workers")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default results/<spec name>)")
    p.add_argument("--resume", action="store_true",
                   help="complete an existing DIR/results.csv: run only the trials it lacks")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster: tcp://host:port, or 'local' for a local Dask cluster")
    p.add_argument("--connect-timeout", type=float, default=CONNECT_TIMEOUT_S, metavar="SECONDS",
                   help=f"how long to wait for the Dask scheduler and a worker (default {CONNECT_TIMEOUT_S:g})")
    p.add_argument("--dry-run", action="store_true",
                   help="check the spec and print the plan, run nothing")
    p.add_argument("--analyze", action=argparse.BooleanOptionalAction, default=True,
                   help="run `ei-forage analyze DIR` at the end (default on)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")


def command_line(args: argparse.Namespace, out: Path) -> str:
    """The command that reproduces this run (recorded in sweep.json and the report)."""
    parts = ["ei-forage", "sweep", args.spec, "--out", str(out)]
    if args.workers is not None:
        parts += ["--workers", str(args.workers)]
    if args.scheduler:
        parts += ["--scheduler", args.scheduler]
    if args.resume:
        parts.append("--resume")
    return shlex.join(parts)


def run(args: argparse.Namespace) -> int:
    from ei_sim.cli.usage import fail

    try:
        spec = load_spec(args.spec)
    except ConfigError as e:
        return fail(str(e))
    out = Path(args.out) if args.out else Path("results") / spec.name
    if args.workers is not None and args.workers < 1:
        return fail(f"--workers must be >= 1, got {args.workers}")
    if args.connect_timeout <= 0 or not math.isfinite(args.connect_timeout):
        return fail("--connect-timeout must be a positive number of seconds")
    if args.dry_run:
        try:
            todo, done_before, extra = plan(spec, out, args.resume)
        except ConfigError as e:
            return fail(str(e))
        print(describe_plan(spec, out, len(todo), done_before))
        print(estimate_line(todo, args.workers or os.cpu_count() or 1))
        return 0
    try:
        _say_length(spec, out, args)
        result = run_sweep(spec, out, workers=args.workers, scheduler=args.scheduler,
                           resume=args.resume, progress=args.progress,
                           command=command_line(args, out), connect_timeout_s=args.connect_timeout)
    except ConfigError as e:
        return fail(str(e))
    except SweepAborted as e:
        print(f"ei-forage sweep: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        return fail(f"cannot write to {str(out)!r}: {e.strerror or e}")
    if result.ran:
        print(f"ei-forage sweep: {result.ran} trial(s) in {result.wall_s:.1f} s "
              f"({result.rate:.2f} trials/s); {result.already_done + result.ran} of "
              f"{result.planned} in {out / RESULTS}", file=sys.stderr)
    if result.failed:
        print(f"ei-forage sweep: {result.failed} trial(s) failed; see {out / FAILURES}; "
              "--resume retries them", file=sys.stderr)
    if args.analyze:
        from ei_sim.experiments import analyze

        try:
            res = analyze.analyze_dirs([out], out, command=shlex.join(["ei-forage", "analyze", str(out)]))
        except ConfigError as e:
            return fail(str(e))
        print(f"ei-forage sweep: analysis in {res.report}", file=sys.stderr)
    return 1 if result.failed else 0


#: a sweep of more trials than this says how long it will take before it starts
LONG_SWEEP_TRIALS = 50


def _say_length(spec: SweepSpec, out: Path, args: argparse.Namespace) -> None:
    """One line on stderr before a long sweep starts: its trials and the measured estimate
    that ``--dry-run`` prints (a few seconds of short trials)."""
    todo, done_before, _extra = plan(spec, out, args.resume)
    if len(todo) <= LONG_SWEEP_TRIALS or args.scheduler:
        return
    workers = args.workers or os.cpu_count() or 1
    print(f"ei-forage sweep: {len(todo)} trials to run ({done_before} done before); "
          + estimate_line(todo, workers).strip() + "; Ctrl-C stops it, --resume carries on",
          file=sys.stderr, flush=True)


ESTIMATE_S = 10.0  # simulated seconds of the trial measured per group size


def estimate_line(todo: list, workers: int) -> str:
    """``--dry-run``'s time estimate: one short headless trial (``ESTIMATE_S`` simulated
    seconds, after a warm-up) per group size to run, scaled to each trial's length,
    summed and shared among the workers."""
    import time
    from dataclasses import replace

    from ei_sim.world.runner import run_trial

    if not todo:
        return "  time estimate: nothing to run"
    by_size: dict[int, object] = {}
    for t in todo:
        by_size.setdefault(t.cfg.robots, t)
    per_s: dict[int, float] = {}  # wall seconds per simulated second, per group size
    for k, (n, t) in enumerate(sorted(by_size.items())):
        short = replace(t.cfg, duration_s=min(ESTIMATE_S, t.cfg.duration_s), checkpoints_s=())
        if k == 0:
            run_trial(short, t.seed)  # warm-up: imports, the kernels' cache
        t0 = time.perf_counter()
        run_trial(short, t.seed)
        per_s[n] = (time.perf_counter() - t0) / short.duration_s
    serial = sum(per_s[t.cfg.robots] * t.cfg.duration_s for t in todo)
    wall = serial / max(1, min(workers, len(todo)))
    measured = ", ".join(f"{n} robots {1 / v:.0f}x real time" for n, v in sorted(per_s.items()))
    return (f"  time estimate: about {_duration(wall)} on {min(workers, len(todo))} worker(s) "
            f"({_duration(serial)} of trials; measured now on this machine, a {ESTIMATE_S:g} s "
            f"trial per group size: {measured})")


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def describe_plan(spec: SweepSpec, out: Path, todo: int, done_before: int) -> str:
    sizes = sorted({p.robots for p in spec.points})
    lines = [f"sweep {spec.name} ({spec.source}): {spec.description}".rstrip(": "),
             f"  {len(spec.points)} points x {len(spec.seeds)} seeds"
             + (f" x {len(spec.variants)} [vary] combinations" if spec.variants else "")
             + f" = {len(spec)} trials of "
             f"{spec.duration_s:g} s (checkpoints {', '.join(f'{c:g}' for c in spec.checkpoints_s)} s)",
             f"  group sizes {sizes}; config hash {spec.config_hash}",
             # every field some variant sets ([[variants]] blocks may set different ones)
             *([f"  [vary] {', '.join(dict.fromkeys(k for v in spec.variants for k in v.values))}"]
               if spec.variants else []),
             f"  output {out / RESULTS}: {done_before} done, {todo} to run"]
    by_cost: dict[str, list[str]] = {}
    for p in spec.points:
        sel = by_cost.setdefault(p.cost, [])
        if p.selector not in sel:
            sel.append(p.selector)
    for c, sels in by_cost.items():
        lines.append(f"  cost {c}: {', '.join(sels)}")
    return "\n".join(lines)
