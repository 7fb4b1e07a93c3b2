"""``ei-forage acim-train``: learn ACIM's CCC thresholds offline (:mod:`ei_sim.experiments.acim_train`)
and write the table the ``acim`` selectors read."""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from pathlib import Path

from ei_coordination.config import ConfigError, TrialConfig
from ei_coordination.selectors.acim import table_to_json, thresholds_world
from ei_msgs_py.records import Method

from ei_sim.cli.common import number, positive_int
from ei_sim.experiments.acim_train import (
    DEFAULT_DURATION,
    DEFAULT_OUT,
    DEFAULT_SEED_BASE,
    DEFAULT_SIZES,
    DEFAULT_TRIALS,
    VARIANTS,
    format_table,
    train,
    trial_config,
)

# ------------------------------------------------------------------- arguments


def _int_list(text: str, positive: bool) -> tuple[int, ...]:
    items = [t.strip() for t in text.split(",")]
    try:
        vals = tuple(int(t) for t in items)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if positive and any(v < 1 for v in vals):
        raise argparse.ArgumentTypeError(f"expected positive integers, got {text!r}")
    if any(not 0 <= v < 2 ** 63 for v in vals):
        raise argparse.ArgumentTypeError(f"expected integers in [0, 2**63), got {text[:40]!r}")
    if len(set(vals)) != len(vals):
        raise argparse.ArgumentTypeError(f"duplicate values in {text!r}")
    return vals


def _sizes(text: str) -> tuple[int, ...]:
    return tuple(sorted(_int_list(text, positive=True)))


def _seeds(text: str) -> tuple[int, ...]:
    return _int_list(text, positive=False)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sizes", type=_sizes, default=DEFAULT_SIZES, metavar="N,N,...",
                   help="group sizes to train at (default 3,15,39)")
    p.add_argument("--trials", type=positive_int, default=None, metavar="K",
                   help=f"trials per (size, method, cost): seeds {DEFAULT_SEED_BASE}.. "
                        f"{DEFAULT_SEED_BASE}+K-1 (default {DEFAULT_TRIALS})")
    p.add_argument("--seeds", type=_seeds, default=None, metavar="S,S,...",
                   help="explicit trial seeds (instead of --trials)")
    p.add_argument("--duration", type=number("a positive number of seconds"), default=DEFAULT_DURATION, metavar="SECONDS",
                   help="simulated length of each trial (default 1200)")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="FILE",
                   help=f"thresholds file to write (default {DEFAULT_OUT})")
    p.add_argument("--workers", type=positive_int, default=None, metavar="W",
                   help="worker processes (default: the number of CPUs)")
    p.add_argument("--world", default="teambots", metavar="NAME",
                   help="named world the trials run in (default teambots; docs/world.md)")
    p.add_argument("--config", default=None, metavar="FILE",
                   help="base trial config (world, robot, cost rates, acim.window_s, ...)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one base config field (repeatable)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")


def _base_config(args: argparse.Namespace) -> TrialConfig:
    """The config every training trial starts from: defaults, --config, --set."""
    from ei_sim.cli.common import config_from_args

    ns = argparse.Namespace(_default_robots=TrialConfig().robots, _default_duration=None,
                            world=args.world, config=args.config, set=list(args.set), robots=None,
                            selector=None, duration=None, cost=None)
    return config_from_args(ns)


def _seed_list(args: argparse.Namespace) -> tuple[int, ...]:
    if args.seeds is not None:
        if args.trials is not None and args.trials != len(args.seeds):
            raise ConfigError(f"--trials {args.trials} disagrees with the {len(args.seeds)} --seeds given")
        return args.seeds
    k = DEFAULT_TRIALS if args.trials is None else args.trials
    return tuple(range(DEFAULT_SEED_BASE, DEFAULT_SEED_BASE + k))


def canonical_command(args: argparse.Namespace, seeds: tuple[int, ...], workers: int) -> str:
    """The command line with every choice explicit: running it reproduces the file."""
    parts = ["ei-forage", "acim-train", "--sizes", ",".join(map(str, args.sizes)),
             "--seeds", ",".join(map(str, seeds)), "--duration", f"{args.duration:g}",
             "--out", args.out, "--workers", str(workers), "--world", args.world]
    if args.config:
        parts += ["--config", args.config]
    for item in args.set:
        parts += ["--set", item]
    return shlex.join(parts)


# ------------------------------------------------------------------------- run


def run(args: argparse.Namespace) -> int:
    from ei_sim.cli.usage import fail

    try:
        base = _base_config(args)
        seeds = _seed_list(args)
        for v in VARIANTS:  # every trial config must be valid before any trial runs
            for s in args.sizes:
                trial_config(base, v, s, Method.NOISE, args.duration)
    except ConfigError as e:
        return fail(str(e))
    out = Path(args.out)
    if not out.parent.is_dir():
        return fail(f"cannot write {args.out!r}: directory {str(out.parent)!r} does not exist")
    workers = args.workers or os.cpu_count() or 1
    print(f"ei-forage acim-train: {_length(base, args.sizes, seeds, args.duration, workers)}",
          file=sys.stderr, flush=True)
    tables, provenance = train(base, args.sizes, seeds, args.duration, workers, args.progress)
    provenance = {"command": canonical_command(args, seeds, workers),
                  "world": thresholds_world(base), **provenance}  # a trial of another world warns
    doc = table_to_json(tables["fuel_aware"], tables["fuel_unaware"], provenance)
    tmp = out.with_name(out.name + ".tmp")
    try:
        tmp.write_text(json.dumps(doc, indent=2) + "\n")
        tmp.replace(out)
    except OSError as e:
        return fail(f"cannot write {args.out!r}: {e.strerror}")
    print("\n".join(report_lines(tables, provenance, args.out)))
    return 0


def _length(base: TrialConfig, sizes, seeds, duration: float, workers: int) -> str:
    """How long the training will take, said before it starts: its trials and the sweep's
    measured estimate (a short trial per group size on this machine)."""
    from types import SimpleNamespace

    from ei_sim.cli.sweep import estimate_line

    todo = [SimpleNamespace(cfg=trial_config(base, v, s, m, duration), seed=seed)
            for v in VARIANTS for s in sizes for m in Method for seed in seeds]
    return f"{len(todo)} trials of {duration:g} s; " + estimate_line(todo, workers).strip()


def report_lines(tables: dict, provenance: dict, out: str) -> list[str]:
    """What training found: per variant, each group size's best method and its operating
    CCC (the mean deliveries of every method beside it), the thresholds, how to use them."""
    lines = []
    for key, t in tables.items():
        variant = provenance["variants"][key]
        methods = list(provenance["methods"])
        lines.append(f"{key}: cost {variant['cost_scenario']}, fuel weight {variant['fuel_weight']:g}")
        lines.append(f"  {'robots':>6}  {'chosen':>10}  {'CCC':>8}  "
                     + "  ".join(f"{m + ' pucks':>16}" for m in methods))
        delivered = {(r["robots"], r["method"]): r["deliveries_mean"] for r in variant["results"]}
        for b in variant["best"]:
            lines.append(f"  {b['robots']:>6}  {b['method']:>10}  {b['operating_ccc']:>8.3f}  "
                         + "  ".join(f"{delivered.get((b['robots'], m), float('nan')):>16.2f}"
                                     for m in methods))
        lines.append(f"  thresholds (CCC bands): {format_table(t)}")
        for skip in variant.get("skipped", []):
            lines.append(f"  no bound: {skip}")
    lines.append(f"wrote {out} (trained in the {provenance['world']!r} world)")
    lines.append(f"use it: ei-forage sim --selector acim --set acim.thresholds_file={out}"
                 " (also a config file's [acim] thresholds_file, or a sweep spec's"
                 f" [config.acim] thresholds_file = \"{out}\")")
    return lines


