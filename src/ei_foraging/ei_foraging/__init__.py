"""The project's Python API: run a trial from Python and get its summary and time series.

>>> import ei_foraging
>>> trial = ei_foraging.run_trial({"robots": 5, "selector": "ei", "duration_s": 60}, seed=1)
>>> trial.summary.pucks_delivered                     # doctest: +SKIP
4
>>> trial.series.delivered[-1] == trial.summary.pucks_delivered
True
>>> sorted(trial.series.shares)                       # doctest: +SKIP
['aggression', 'foraging', 'noise', 'repel']

``run_trial(config, seed)`` is ``ei-forage sim``: the same headless runner, the same pure
function of (config, seed), the same :class:`TrialSummary` as ``sim --json`` (its
fields, whatever they are in this version: :func:`summary_fields`).  ``config`` is a
:class:`TrialConfig`, a mapping in the config file's layout (``{"robots": 15, "world":
{"arena_size": 8.0}, "cost": {"scenario": "known"}}``), or None for the defaults.  The
time series is sampled every ``every`` ticks (default 10: once a simulated second) and
at the end: the cumulative deliveries, and the share of the robots foraging, out of fuel
and in each coordination method.  No ROS here: it runs in any Python process.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ei_coordination.config import ConfigError, TrialConfig, from_mapping
from ei_msgs_py.records import Method
from ei_sim.world.summary import FIELDS, TrialSummary

__all__ = ["ConfigError", "TimeSeries", "Trial", "TrialConfig", "TrialSummary", "check_seed",
           "config", "run_trial", "summary_fields"]

FORAGING, DEAD = "foraging", "dead"


@dataclass
class TimeSeries:
    """A trial sampled over time: ``time_s[k]``, ``tick[k]``, ``delivered[k]`` (pucks
    delivered by then, cumulative) and ``shares[state][k]`` (fraction 0-1 of the robots in
    that state: ``foraging`` (at the task), ``dead`` (out of fuel), or a method's label)."""

    time_s: np.ndarray
    tick: np.ndarray
    delivered: np.ndarray
    shares: dict[str, np.ndarray] = field(default_factory=dict)

    def rows(self) -> list[dict[str, float]]:
        """One dict a sample (tidy rows: ``csv.DictWriter`` writes them; with pandas, which
        the project does not install, ``pandas.DataFrame(series.rows())``)."""
        return [{"time_s": float(self.time_s[k]), "tick": int(self.tick[k]),
                 "delivered": int(self.delivered[k]),
                 **{f"share_{s}": float(v[k]) for s, v in self.shares.items()}}
                for k in range(self.tick.size)]


@dataclass
class Trial:
    """What :func:`run_trial` returns: the config and seed, the summary (``sim --json``),
    the time series and the closed conflict events."""

    config: TrialConfig
    seed: int
    summary: TrialSummary
    series: TimeSeries
    events: list = field(repr=False, default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """The summary's fields and the series as lists (JSON-ready)."""
        s = self.series
        return {"summary": self.summary.to_dict(),
                "series": {"time_s": s.time_s.tolist(), "tick": s.tick.tolist(),
                           "delivered": s.delivered.tolist(),
                           "shares": {k: v.tolist() for k, v in s.shares.items()}}}


def summary_fields() -> tuple[str, ...]:
    """The fields of a :class:`TrialSummary` in this version."""
    return FIELDS


#: the config's sections: each is a mapping of its fields, never a bare value
SECTIONS = ("world", "cost", "robot", "learning", "acim")


def _check_sections(mapping: Mapping[str, Any]) -> None:
    """``{"cost": "known"}`` is refused with the form that works beside it."""
    for name in SECTIONS:
        value = mapping.get(name)
        if value is not None and not isinstance(value, Mapping):
            shown = json.dumps(value) if isinstance(value, (str, int, float)) else "..."
            hint = (f'{{"cost": {{"scenario": {shown}}}}}' if name == "cost" else
                    f'world={value!r} (the named world; --world)' if name == "world" else
                    f'{{"{name}": {{"FIELD": value}}}}')
            raise ConfigError(f"config section {name!r} must be a mapping of its fields, got "
                              f"{str(value)[:40]!r}; e.g. {hint}")


def check_seed(seed: Any) -> int:
    """The seed as ``ei-forage``'s ``--seed`` takes it: an integer in [0, 2**63); a bool,
    a float or a string is refused with the same words (it was rounded or parsed)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ConfigError(f"expected a seed (an integer), got {str(seed)[:40]!r}")
    if not 0 <= int(seed) < 2 ** 63:
        raise ConfigError(f"a seed must be in [0, 2**63), got {str(seed)[:40]}")
    return int(seed)


def config(data: TrialConfig | Mapping[str, Any] | None = None, *, world: str | None = None,
           density: str | float | None = None, **fields: Any) -> TrialConfig:
    """A validated config, as ``ei-forage sim`` builds it: the named ``world``'s defaults
    (``teambots``, ``direct``, ``solver``: ``--world``), then ``data`` (a TrialConfig, a
    mapping in the config file's layout, or None), then ``fields`` (top-level fields:
    ``robots=15, selector="ei"``), then ``density`` (``"paper"`` or robots per m^2:
    ``--density``, which sizes the arena, the pucks and the homes)."""
    from ei_coordination.config import DENSITY_FIELDS, at_density, parse_density, world_config

    if isinstance(data, TrialConfig):
        if world is not None:
            raise ConfigError("world= names the defaults a config starts from; a TrialConfig "
                              "already has its world")
        base = data
        mapping: dict[str, Any] = {}
    else:
        if data is not None and not isinstance(data, Mapping):
            raise ConfigError(f"config must be a TrialConfig, a mapping or None, got "
                              f"{type(data).__name__}")
        base = world_config(world if world is not None else "teambots", TrialConfig())
        mapping = dict(data or {})
    mapping.update(fields)
    _check_sections(mapping)
    cfg = from_mapping(mapping, base=base) if mapping else base
    if density is not None:
        sized = [f for f in DENSITY_FIELDS
                 if f.partition(".")[2] in (mapping.get("world") or {})]
        if sized:
            raise ConfigError(f"density sizes the world itself; it cannot be combined with "
                              f"{sized[0]}")
        return at_density(cfg, parse_density(str(density)))
    return cfg.validate()


class _Sampler:
    def __init__(self, cfg: TrialConfig, every: int):
        self.every, self.ticks, self.n = every, cfg.ticks, cfg.robots
        self.labels = [m.label for m in Method]
        self.tick: list[int] = []
        self.delivered: list[int] = []
        self.counts: list[np.ndarray] = []  # per sample: foraging, dead, then each method

    def __call__(self, world, batch) -> None:
        t = world.tick
        if t % self.every and t != self.ticks:
            return
        method = np.asarray(batch.coord.method)
        alive = np.asarray(world.alive, dtype=bool)
        c = np.zeros(2 + len(self.labels))
        c[0] = np.count_nonzero(alive & (method < 0))
        c[1] = np.count_nonzero(~alive)
        for j in range(len(self.labels)):
            c[2 + j] = np.count_nonzero(alive & (method == j))
        self.tick.append(t)
        self.delivered.append(len(world.deliveries))
        self.counts.append(c / max(self.n, 1))

    def series(self, dt: float) -> TimeSeries:
        tick = np.array(self.tick, dtype=np.int64)
        counts = np.array(self.counts).reshape(len(self.counts), 2 + len(self.labels))
        names = [FORAGING, DEAD] + self.labels
        return TimeSeries(tick * dt, tick, np.array(self.delivered, dtype=np.int64),
                          {name: counts[:, j] for j, name in enumerate(names)})


def run_trial(config_: TrialConfig | Mapping[str, Any] | None = None, seed: int = 0, *,
              every: int = 10, world: str | None = None,
              density: str | float | None = None) -> Trial:
    """Run one headless trial of ``config_`` with ``seed``: :class:`Trial` (summary, time
    series every ``every`` ticks and at the end, events).  ``world`` and ``density`` are
    ``sim``'s ``--world`` and ``--density`` (:func:`config`).  A bad config or seed raises
    :class:`ConfigError` with the one-line message ``ei-forage`` would print."""
    from ei_coordination.selectors import load_needs
    from ei_sim.world.runner import run_trial as run

    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ConfigError(f"every must be a positive number of ticks, got {every!r}")
    seed = check_seed(seed)
    cfg = config(config_, world=world, density=density)
    sampler = _Sampler(cfg, every)
    result = run(cfg, seed, thresholds=load_needs(cfg), observe=sampler)
    return Trial(cfg, seed, result.summary, sampler.series(cfg.world.dt), result.events)
