"""``ei-forage acim-train``: learn ACIM's CCC thresholds offline (Rosenfeld et al. 2008).

ACIM is the paper's offline-learned baseline, so its thresholds must come from
trials, not from us.  This command runs fixed-method trials (noise, aggression,
repel) at several group sizes, twice over:

* the ``fuel_aware`` table (selector ``acim``) under the *nominal known* cost model
  (cost scenario ``known``), its CCC weighing fuel by ``acim.fuel_weight``;
* the ``fuel_unaware`` table (selector ``acim-nofuel``) under no costs (``none``),
  its CCC counting time only.

For every trial it measures the team's deliveries and the robots' mean CCC, where a
robot's CCC is the mean of the values :func:`ei_coordination.selectors.acim.decision_costs`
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

import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from importlib import metadata
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from ei_coordination.config import TrialConfig
from ei_coordination.selectors.acim import Thresholds, decision_costs
from ei_msgs_py.records import ConflictEvent, Method

DEFAULT_SIZES = (3, 15, 39)
DEFAULT_TRIALS = 4
DEFAULT_SEED_BASE = 7000  # training seeds, kept away from the evaluation sweeps' 0, 1, ...
DEFAULT_DURATION = 1200.0
DEFAULT_OUT = "acim_thresholds.json"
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
        "deliveries": int(result.summary.pucks_delivered),
        "delivered_time_avg": sum(ticks - t for t in delivered) / ticks,
        "ccc": trial_ccc(result.events, cfg.world.dt, cfg.acim.window_s, fuel_weight),
        "coordination_share": coordination_share(result.events, cfg.robots, cfg.duration_s),
        "conflicts": len(result.events),
        "dead_robots": int(result.summary.dead_robots),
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
    return min(Method, key=lambda m: (-stats[m]["deliveries_mean"],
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
        for m in Method:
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
            for m in Method:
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
        "methods": [m.label for m in Method],
        "ccc": {"window_s": base.acim.window_s, "fuel_weight": base.acim.fuel_weight,
                "dt": base.world.dt,
                "measure": "per robot the mean of its CCC at its conflict starts "
                           "(ei_coordination.selectors.acim.decision_costs), then the mean over robots "
                           "with at least one conflict, then over trials"},
        "nominal_rates": dict(zip((m.label for m in Method), base.cost.nominal_rates())),
        "rule": RULE,
        "variants": variants,
    }
    return tables, provenance


def format_table(t: Thresholds) -> str:
    """``noise | 0.12 | repel``: methods with the bounds between them."""
    parts = [t.methods[0].label]
    for b, m in zip(t.bounds, t.methods[1:]):
        parts += [f"{b:g}", m.label]
    return " | ".join(parts)
