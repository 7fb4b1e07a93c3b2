"""``ei-forage acim-train``: learn ACIM's CCC thresholds offline (Rosenfeld et al. 2008).

ACIM is the paper's offline-learned baseline, so its thresholds must come from
trials, not from us.  This command runs fixed-method trials (noise, aggression,
repel) at several group sizes, twice over:

* the ``fuel_aware`` table (selector ``acim``) under the *nominal known* cost model
  (cost scenario ``known``), its CCC weighing fuel by ``acim.fuel_weight``;
* the ``fuel_unaware`` table (selector ``acim-nofuel``) under no costs (``none``),
  its CCC counting time only.

For every trial it measures the team's deliveries and the robots' mean CCC, where a
robot's CCC is the mean of the values :func:`ei_coordination.acim.decision_costs`
says it would have computed at its conflict starts -- the same function of the same
timeline the selector uses at run time.  Then, per variant (the rule, also in
``docs/acim.md`` and in the file's provenance):

1. per group size, the *best* method has the most mean deliveries; ties go to the
   larger time-averaged delivered count (pucks delivered earlier), then to the
   method order noise < aggression < repel;
2. the *operating point* of a size is the mean CCC of its best method: what ACIM
   would measure there once it uses the right method;
3. sizes ascending, the table starts with the smallest size's best method; where
   the best method changes between consecutive sizes k and k+1, a bound is placed
   at the midpoint of their operating points and the new method takes the band
   above it -- provided the operating point rises (o_{k+1} > o_k) and the midpoint
   lies above the previous bound; otherwise the CCC cannot tell those sizes apart,
   no bound is placed, and the change is recorded under ``skipped``.

Trials are pure functions of (config, seed) and results are gathered by key, so
the file is byte-identical whatever ``--workers`` is (except for the command line
it records).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from importlib import metadata
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from ei_coordination.acim import Thresholds, decision_costs, table_to_json
from ei_coordination.config import ConfigError, TrialConfig
from ei_msgs_py.records import ConflictEvent, Method

from ei_sim.cli.common import positive_int

DEFAULT_SIZES = (3, 15, 39)
DEFAULT_TRIALS = 4
DEFAULT_SEED_BASE = 7000  # training seeds, kept away from the evaluation sweeps' 0, 1, ...
DEFAULT_DURATION = 1200.0
DEFAULT_OUT = "acim_thresholds.json"
METHODS = tuple(Method)
ROUND = 6  # decimals kept in the file: readable, and what the loaded table uses


@dataclass(frozen=True)
class Variant:
    key: str  # table name in the file
    scenario: str  # cost scenario its trials run under
    fuel_aware: bool


VARIANTS = (Variant("fuel_aware", "known", True), Variant("fuel_unaware", "none", False))

RULE = ("best method per size = most mean deliveries (ties: larger time-averaged delivered "
        "count, then noise < aggression < repel); operating point = mean CCC of the best method; "
        "sizes ascending, where the best method changes a bound is placed at the midpoint of the "
        "two sizes' operating points, if the operating point rises and the midpoint exceeds the "
        "previous bound (else no bound, listed under 'skipped')")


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


def _duration(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not (v > 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return v


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sizes", type=_sizes, default=DEFAULT_SIZES, metavar="N,N,...",
                   help="group sizes to train at (default 3,15,39)")
    p.add_argument("--trials", type=positive_int, default=None, metavar="K",
                   help=f"trials per (size, method, cost): seeds {DEFAULT_SEED_BASE}.. "
                        f"{DEFAULT_SEED_BASE}+K-1 (default {DEFAULT_TRIALS})")
    p.add_argument("--seeds", type=_seeds, default=None, metavar="S,S,...",
                   help="explicit trial seeds (instead of --trials)")
    p.add_argument("--duration", type=_duration, default=DEFAULT_DURATION, metavar="SECONDS",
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


# ---------------------------------------------------------------------- trials


def trial_config(base: TrialConfig, variant: Variant, robots: int, method: Method,
                 duration: float) -> TrialConfig:
    return replace(base, robots=robots, selector=method.label, duration_s=duration,
                   cost=replace(base.cost, scenario=variant.scenario)).validate()


def trial_ccc(events: list[ConflictEvent], dt: float, window_s: float, fuel_weight: float) -> float:
    """The robots' mean CCC: per robot, the mean CCC at its conflict starts; then the mean.

    Robots that never met a conflict made no decision and are left out; a trial with
    no conflict at all has CCC 0.
    """
    by_robot: dict[int, list[ConflictEvent]] = {}
    for ev in events:
        by_robot.setdefault(ev.robot, []).append(ev)
    means = []
    for r in sorted(by_robot):
        evs = sorted(by_robot[r], key=lambda e: e.index)
        costs = decision_costs(evs, dt, window_s, fuel_weight)
        means.append(sum(costs) / len(costs))
    return sum(means) / len(means) if means else 0.0


def coordination_share(events: list[ConflictEvent], robots: int, duration: float) -> float:
    """Whole-trial fraction of robot-time spent coordinating (a diagnostic only)."""
    return sum(e.i_active for e in events) / (robots * duration)


def run_one(job: tuple[TrialConfig, int, float]) -> dict[str, Any]:
    """One training trial in a worker: its deliveries and CCC (small, picklable)."""
    from ei_sim.world.runner import run_trial

    cfg, seed, fuel_weight = job
    result = run_trial(cfg, seed)
    ticks = cfg.ticks
    delivered = [d.tick for d in result.world.deliveries]
    return {
        "deliveries": int(result.summary["pucks_delivered"]),
        "delivered_time_avg": sum(ticks - t for t in delivered) / ticks,
        "ccc": trial_ccc(result.events, cfg.world.dt, cfg.acim.window_s, fuel_weight),
        "coordination_share": coordination_share(result.events, cfg.robots, cfg.duration_s),
        "conflicts": len(result.events),
        "dead_robots": int(result.summary["dead_robots"]),
    }


def run_jobs(jobs: dict[tuple, tuple[TrialConfig, int, float]], workers: int,
             progress: bool | None) -> dict[tuple, dict[str, Any]]:
    """Run every job; results keyed like the jobs, so completion order never matters."""
    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else progress
    # biggest groups first: the pool's tail is then short trials
    keys = sorted(jobs, key=lambda k: (-jobs[k][0].robots, k))
    out: dict[tuple, dict[str, Any]] = {}
    with tqdm(total=len(keys), desc="acim-train", unit="trial", disable=not show,
              file=sys.stderr, leave=False) as bar:
        if workers == 1:
            for k in keys:
                out[k] = run_one(jobs[k])
                bar.update(1)
        else:
            # spawn: workers start clean whatever threads the parent has
            with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
                futures = {k: pool.submit(run_one, jobs[k]) for k in keys}
                for k in keys:
                    out[k] = futures[k].result()
                    bar.update(1)
    return out


# ------------------------------------------------------------------------ rule


def best_method(stats: dict[Method, dict[str, float]]) -> Method:
    """Most mean deliveries; ties: larger time-averaged delivered count, then method order."""
    return min(METHODS, key=lambda m: (-stats[m]["deliveries_mean"],
                                       -stats[m]["delivered_time_avg_mean"], int(m)))


def learn_thresholds(per_size: dict[int, dict[Method, dict[str, float]]]
                     ) -> tuple[Thresholds, list[dict[str, Any]], list[dict[str, Any]]]:
    """The documented rule (module docstring): table, per-size bests, skipped changes."""
    sizes = sorted(per_size)
    best = [best_method(per_size[s]) for s in sizes]
    op = [round(per_size[s][b]["ccc_mean"], ROUND) for s, b in zip(sizes, best)]
    bounds: list[float] = []
    methods: list[Method] = [best[0]]
    skipped: list[dict[str, Any]] = []
    for k in range(len(sizes) - 1):
        nxt = best[k + 1]
        if nxt == methods[-1]:
            continue
        mid = round((op[k] + op[k + 1]) / 2, ROUND)
        if op[k + 1] > op[k] and (not bounds or mid > bounds[-1]):
            bounds.append(mid)
            methods.append(nxt)
        else:
            skipped.append({"between": [sizes[k], sizes[k + 1]], "to": nxt.label,
                            "operating_points": [op[k], op[k + 1]],
                            "reason": "operating point does not rise" if op[k + 1] <= op[k]
                            else "midpoint not above the previous bound"})
    bests = [{"robots": s, "method": b.label, "operating_ccc": o} for s, b, o in zip(sizes, best, op)]
    return Thresholds(tuple(bounds), tuple(methods)), bests, skipped


def _mean(xs: list[float]) -> float:
    return sum(xs) / len(xs)


def summarize_variant(results: dict[tuple, dict[str, Any]], variant: Variant,
                      sizes: tuple[int, ...], seeds: tuple[int, ...]
                      ) -> tuple[Thresholds, dict[str, Any]]:
    per_size: dict[int, dict[Method, dict[str, float]]] = {}
    rows = []
    for s in sizes:
        per_size[s] = {}
        for m in METHODS:
            trials = [results[(variant.key, s, int(m), seed)] for seed in seeds]
            st = {
                "deliveries_mean": round(_mean([t["deliveries"] for t in trials]), ROUND),
                "delivered_time_avg_mean": round(_mean([t["delivered_time_avg"] for t in trials]), ROUND),
                "ccc_mean": round(_mean([t["ccc"] for t in trials]), ROUND),
                "coordination_share_mean": round(_mean([t["coordination_share"] for t in trials]), ROUND),
                "conflicts_mean": round(_mean([t["conflicts"] for t in trials]), ROUND),
                "dead_robots_mean": round(_mean([t["dead_robots"] for t in trials]), ROUND),
            }
            per_size[s][m] = st
            rows.append({"robots": s, "method": m.label, **st,
                         "deliveries": [t["deliveries"] for t in trials],
                         "ccc": [round(t["ccc"], ROUND) for t in trials]})
    table, bests, skipped = learn_thresholds(per_size)
    return table, {"cost_scenario": variant.scenario, "results": rows, "best": bests,
                   "skipped": skipped}


def _version() -> str:
    try:
        return metadata.version("ei-foraging")
    except metadata.PackageNotFoundError:
        return "unknown"


def _revision() -> str:
    """``git describe`` of the source tree the trials ran (the simulator decides the
    thresholds, so the package version alone may not identify it); "" outside git."""
    import subprocess

    try:
        r = subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True,
                           text=True, timeout=10, cwd=Path(__file__).resolve().parent)
    except (OSError, subprocess.SubprocessError):
        return ""
    return r.stdout.strip() if r.returncode == 0 else ""


def train(base: TrialConfig, sizes: tuple[int, ...], seeds: tuple[int, ...], duration: float,
          workers: int, progress: bool | None = None) -> tuple[dict[str, Thresholds], dict[str, Any]]:
    """Run the training trials and apply the rule: tables by variant and provenance."""
    jobs: dict[tuple, tuple[TrialConfig, int, float]] = {}
    for v in VARIANTS:
        fw = base.acim.fuel_weight if v.fuel_aware else 0.0
        for s in sizes:
            for m in METHODS:
                cfg = trial_config(base, v, s, m, duration)
                for seed in seeds:
                    jobs[(v.key, s, int(m), seed)] = (cfg, seed, fw)
    results = run_jobs(jobs, workers, progress)
    tables: dict[str, Thresholds] = {}
    variants: dict[str, Any] = {}
    for v in VARIANTS:
        tables[v.key], variants[v.key] = summarize_variant(results, v, sizes, seeds)
        variants[v.key]["fuel_weight"] = base.acim.fuel_weight if v.fuel_aware else 0.0
    provenance = {
        "package_version": _version(),
        "source_revision": _revision(),
        "sizes": list(sizes),
        "seeds": list(seeds),
        "duration_s": duration,
        "methods": [m.label for m in METHODS],
        "ccc": {"window_s": base.acim.window_s, "fuel_weight": base.acim.fuel_weight,
                "dt": base.world.dt,
                "measure": "per robot the mean of its CCC at its conflict starts "
                           "(ei_coordination.acim.decision_costs), then the mean over robots "
                           "with at least one conflict, then over trials"},
        "nominal_rates": dict(zip((m.label for m in METHODS), base.cost.nominal_rates())),
        "rule": RULE,
        "variants": variants,
    }
    return tables, provenance


# ------------------------------------------------------------------------- run


def run(args: argparse.Namespace) -> int:
    from ei_sim.cli.main import fail

    try:
        base = _base_config(args)
        seeds = _seed_list(args)
        for v in VARIANTS:  # every trial config must be valid before any trial runs
            for s in args.sizes:
                trial_config(base, v, s, METHODS[0], args.duration)
    except ConfigError as e:
        return fail(str(e))
    out = Path(args.out)
    if not out.parent.is_dir():
        return fail(f"cannot write {args.out!r}: directory {str(out.parent)!r} does not exist")
    workers = args.workers or os.cpu_count() or 1
    tables, provenance = train(base, args.sizes, seeds, args.duration, workers, args.progress)
    provenance = {"command": canonical_command(args, seeds, workers), **provenance}
    doc = table_to_json(tables["fuel_aware"], tables["fuel_unaware"], provenance)
    tmp = out.with_name(out.name + ".tmp")
    try:
        tmp.write_text(json.dumps(doc, indent=2) + "\n")
        tmp.replace(out)
    except OSError as e:
        return fail(f"cannot write {args.out!r}: {e.strerror}")
    for key, t in tables.items():
        print(f"{key}: {format_table(t)}")
    print(f"wrote {args.out}")
    return 0


def format_table(t: Thresholds) -> str:
    """``noise | 0.12 | repel``: methods with the bounds between them."""
    parts = [t.methods[0].label]
    for b, m in zip(t.bounds, t.methods[1:]):
        parts += [f"{b:g}", m.label]
    return " | ".join(parts)
