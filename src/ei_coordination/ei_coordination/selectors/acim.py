"""ACIM: coordination-method selection by offline-learned thresholds on the CCC.

Rosenfeld et al. (2008) let each robot estimate its *combined coordination cost*
(CCC), the rate at which it is spending resources on coordination, and switch
coordination method when that estimate crosses thresholds learned offline; the
paper (Sec. II and IV) uses this as its offline-learned adaptive baseline.  Unlike EI
it has no online learning at all: the mapping CCC -> method is fixed before the
trial, which is exactly why it suffers when the real costs differ from the ones it
was trained with (the "unknown" cost scenario).

The CCC here, for robot i at time ``now`` over the recent window
``[now - W, now)`` with ``W = min(window_s, now)`` (the window cannot reach before
the trial began; at ``now = 0`` the CCC is 0):

    CCC = (T_coord + w * F_coord) / W

* ``T_coord``: seconds of the robot's *active* coordination intervals that fall in
  the window (closed events and the current one, the latter counted up to ``now``
  while it is still active);
* ``F_coord``: fuel its own gauge saw spent in those intervals.  A closed event
  records only the fuel of its whole active interval, so an event that the window
  clips contributes that fuel pro rata to the seconds inside the window (we know
  no finer fuel trajectory);
* ``w``: ``acim.fuel_weight`` for ``acim`` (fuel-aware), 0 for ``acim-nofuel``.

Everything is computed from the robot's own :class:`~ei_coordination.ei.Timeline`,
so, like every selector, ACIM uses only what the robot itself knows.

The thresholds table (one per variant) is an ordered list of CCC bounds
``b_1 < ... < b_{n-1}`` and n methods: a CCC below ``b_1`` selects ``methods[0]``,
a CCC in ``[b_k, b_{k+1})`` selects ``methods[k]``, and a CCC at or above the last
bound selects the last method.  ``ei-forage acim-train`` (``ei_sim.experiments.acim_train``)
learns it; ``docs/acim.md`` gives the rule and the shipped file's provenance.
"""

from __future__ import annotations

import json
import math
from bisect import bisect_right
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from ei_msgs_py import worlds
from ei_msgs_py.records import ConflictEvent, Method

from ei_coordination.inputs import ConfigError, parse_json, read_bounded_text

if TYPE_CHECKING:
    from ei_coordination.config import AcimConfig
from ei_coordination.ei import Timeline
from ei_coordination.selectors.registry import SelectorSpec, register

#: The two tables of a thresholds file, and which selector uses which.
VARIANTS: dict[str, str] = {"acim": "fuel_aware", "acim-nofuel": "fuel_unaware"}
FORMAT = "ei-foraging/acim-thresholds/1"
#: the shipped thresholds of each named world (each trained in its own world; the world
#: profile names its file, ``ei_msgs_py.worlds.ACIM_THRESHOLDS``)
SHIPPED = dict(worlds.ACIM_THRESHOLDS)
DEFAULT_RESOURCE = SHIPPED[worlds.DEFAULT_WORLD]  # trained in the default world


def thresholds_world(cfg: Any) -> str:
    """Which named world's shipped thresholds a trial of ``cfg`` uses
    (``ei_msgs_py.worlds.thresholds_world``: by its world model, steering, event rule
    and home)."""
    return worlds.thresholds_world(cfg.world.model, cfg.robot.control, cfg.robot.event_end,
                                   cfg.world.home_at)


# ---------------------------------------------------------------------------- CCC


def _clip(a: float, b: float, lo: float, hi: float) -> float:
    """Length of [a, b) inside [lo, hi)."""
    return max(0.0, min(b, hi) - max(a, lo))


def windowed_cost(events: Sequence[ConflictEvent], now_tick: int, dt: float, window_s: float,
                  fuel_weight: float, *, current: tuple[int, int, float] | None = None,
                  upto: int | None = None) -> float:
    """The CCC at ``now_tick`` (see the module docstring), in cost units per second.

    ``events`` are the robot's closed events in time order (only their tail is read:
    events are disjoint and ordered, so the scan stops at the first one that ended
    before the window).  ``current`` is the open event, if any, as ``(start_tick,
    end_tick, fuel)`` where ``end_tick`` is where its active interval ended or
    ``now_tick`` if it is still active, and ``fuel`` is what it has spent so far.
    ``upto`` reads only ``events[:upto]`` (without copying the list).  Working in
    ticks keeps the window clipping exact.
    """
    if now_tick <= 0:
        return 0.0
    window_ticks = min(max(1, int(round(window_s / dt))), now_tick)
    lo = now_tick - window_ticks
    time_ticks = 0.0
    fuel = 0.0
    spans: list[tuple[int, int, float]] = []
    if current is not None:
        spans.append(current)
    for j in range((len(events) if upto is None else upto) - 1, -1, -1):
        ev = events[j]
        if ev.active_end_tick <= lo:
            break
        spans.append((ev.start_tick, ev.active_end_tick, ev.fuel))
    for start, end, f in spans:
        inside = _clip(start, end, lo, now_tick)
        if inside <= 0:
            continue
        time_ticks += inside
        if fuel_weight and f:
            fuel += f * inside / (end - start)
    return (time_ticks * dt + fuel_weight * fuel) / (window_ticks * dt)


def timeline_cost(timeline: Timeline, now_tick: int, window_s: float, fuel_weight: float,
                  fuel_now: float | None = None) -> float:
    """The CCC of a robot's :class:`Timeline` at ``now_tick``.

    The current event counts up to ``now_tick`` while active, up to its active end
    otherwise.  Its fuel is known from the timeline once its active interval ended;
    while it is still active the caller may pass the gauge reading ``fuel_now`` (the
    controller does not: it asks at a conflict's first tick, when the current event
    has spent nothing yet).
    """
    cur = timeline.current
    current = None
    if cur is not None:
        if cur.active_end_tick >= 0:
            current = (cur.start_tick, cur.active_end_tick, max(0.0, cur.fuel_start - cur.fuel_end))
        else:
            spent = 0.0 if fuel_now is None else max(0.0, cur.fuel_start - fuel_now)
            current = (cur.start_tick, now_tick, spent)
    return windowed_cost(timeline.closed, now_tick, timeline.dt, window_s, fuel_weight,
                         current=current)


def decision_costs(events: Sequence[ConflictEvent], dt: float, window_s: float,
                   fuel_weight: float) -> list[float]:
    """The CCC one robot would have computed at each of its conflict starts.

    ``events`` are one robot's closed events in time order.  At the start of event j
    the closed events are 0..j-1 and the current one has not run yet, exactly what
    the controller shows :class:`AcimSelector` -- so offline training measures the
    CCC the same way the selector does at run time.
    """
    return [windowed_cost(events, ev.start_tick, dt, window_s, fuel_weight, upto=j)
            for j, ev in enumerate(events)]


# ---------------------------------------------------------------------- thresholds


@dataclass(frozen=True)
class Thresholds:
    """One variant's mapping CCC -> method: ``len(methods) == len(bounds) + 1``."""

    bounds: tuple[float, ...]
    methods: tuple[Method, ...]

    def __post_init__(self) -> None:
        if len(self.methods) != len(self.bounds) + 1:
            raise ValueError("need exactly one more method than bounds")
        if any(not b < c for b, c in zip(self.bounds, self.bounds[1:])):
            raise ValueError("bounds must be strictly increasing")

    def lookup(self, ccc: float) -> Method:
        """The method for this CCC; a CCC equal to a bound belongs to the band above."""
        return self.methods[bisect_right(self.bounds, ccc)]

    def to_json(self) -> dict[str, Any]:
        return {"bounds": list(self.bounds), "methods": [m.label for m in self.methods]}


@dataclass(frozen=True)
class AcimTable:
    """Both variants' thresholds, as loaded from a thresholds file."""

    fuel_aware: Thresholds
    fuel_unaware: Thresholds
    provenance: dict[str, Any]
    source: str = ""

    def for_selector(self, name: str) -> Thresholds:
        try:
            return getattr(self, VARIANTS[name])
        except KeyError:
            raise ValueError(f"not an ACIM selector: {name!r}") from None


def _parse_variant(data: Any, key: str, where: str) -> Thresholds:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: missing table {key!r} (an object with 'bounds' and 'methods')")
    extra = set(data) - {"bounds", "methods"}
    if extra:
        raise ConfigError(f"{where}: {key}: unknown key {sorted(extra)[0]!r}")
    bounds, methods = data.get("bounds"), data.get("methods")
    if not isinstance(bounds, list) or not isinstance(methods, list):
        raise ConfigError(f"{where}: {key}: 'bounds' and 'methods' must both be lists")
    for b in bounds:
        if isinstance(b, bool) or not isinstance(b, (int, float)) or not math.isfinite(b):
            raise ConfigError(f"{where}: {key}: bounds must be finite numbers, got {b!r}")
    if len(methods) != len(bounds) + 1:
        raise ConfigError(f"{where}: {key}: needs one more method than bounds "
                          f"({len(bounds)} bounds, {len(methods)} methods)")
    if any(not b < c for b, c in zip(bounds, bounds[1:])):
        raise ConfigError(f"{where}: {key}: bounds must be strictly increasing, got {bounds}")
    parsed = []
    for m in methods:
        if not isinstance(m, str):
            raise ConfigError(f"{where}: {key}: methods must be names, got {m!r}")
        try:
            parsed.append(Method.parse(m))
        except ValueError as e:
            raise ConfigError(f"{where}: {key}: {e}") from None
    return Thresholds(tuple(float(b) for b in bounds), tuple(parsed))


def parse_thresholds(data: Any, where: str = "thresholds") -> AcimTable:
    """Validate a parsed thresholds document (see :func:`table_to_json`)."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a JSON object at the top level")
    fmt = data.get("format", FORMAT)
    if fmt != FORMAT:
        raise ConfigError(f"{where}: unsupported format {fmt!r}; expected {FORMAT!r}")
    provenance = data.get("provenance", {})
    if not isinstance(provenance, dict):
        raise ConfigError(f"{where}: 'provenance' must be an object")
    return AcimTable(fuel_aware=_parse_variant(data.get("fuel_aware"), "fuel_aware", where),
                     fuel_unaware=_parse_variant(data.get("fuel_unaware"), "fuel_unaware", where),
                     provenance=provenance, source=where)


def table_to_json(fuel_aware: Thresholds, fuel_unaware: Thresholds,
                  provenance: dict[str, Any]) -> dict[str, Any]:
    """The document a thresholds file holds (inverse of :func:`parse_thresholds`)."""
    return {"format": FORMAT, "fuel_aware": fuel_aware.to_json(),
            "fuel_unaware": fuel_unaware.to_json(), "provenance": provenance}


def load_thresholds(path: str | Path = "", world: str = worlds.DEFAULT_WORLD) -> AcimTable:
    """Load a thresholds file; ``""`` means the file shipped with the package for the
    world model ``world`` (``SHIPPED``).

    Every failure (missing file, malformed JSON, wrong structure) is a one-line
    :class:`ConfigError`, so the command line can report it and exit 2.
    """
    if str(path) == "":
        resource = SHIPPED.get(world, DEFAULT_RESOURCE)
        where = f"shipped {resource}"
        try:
            text = resources.files("ei_coordination").joinpath(resource).read_text()
        except (OSError, FileNotFoundError) as e:
            raise ConfigError(f"cannot read the shipped ACIM thresholds: {e}") from None
    else:
        where = str(path)
        text = read_bounded_text(path, "ACIM thresholds file")
    try:
        data = parse_json(text)
    except json.JSONDecodeError as e:
        raise ConfigError(f"malformed ACIM thresholds file {where!r}: {e.msg} "
                          f"(line {e.lineno}, column {e.colno})") from None
    except ConfigError as e:
        raise ConfigError(f"malformed ACIM thresholds file {where!r}: {e}") from None
    except RecursionError:
        raise ConfigError(f"malformed ACIM thresholds file {where!r}: nested too deeply") from None
    return parse_thresholds(data, where)


# ------------------------------------------------------------------------ selector


class AcimSelector:
    """At each conflict start: the method the thresholds give for the robot's CCC.

    Stateless apart from ``last_ccc`` (kept for telemetry and tests): the decision is
    a function of the robot's own timeline and the fixed table, so no random draw is
    consumed and ``observe`` learns nothing.
    """

    def __init__(self, name: str, table: AcimTable, cfg: AcimConfig, dt: float):
        self.name = name
        self.thresholds = table.for_selector(name)
        self.window_s = cfg.window_s
        self.fuel_weight = cfg.fuel_weight if name == "acim" else 0.0
        self.dt = dt
        self.last_ccc = float("nan")

    def ccc(self, tick: int, timeline: Timeline) -> float:
        return timeline_cost(timeline, tick, self.window_s, self.fuel_weight)

    def choose(self, draw: Any, tick: int, timeline: Timeline) -> Method:
        self.last_ccc = self.ccc(tick, timeline)
        return self.thresholds.lookup(self.last_ccc)

    def observe(self, event: ConflictEvent) -> None:
        pass


# ------------------------------------------------------------------ registration


def _load(cfg) -> AcimTable:
    table = load_thresholds(cfg.acim.thresholds_file, thresholds_world(cfg))
    _warn_other_world(table, thresholds_world(cfg))
    return table


_WARNED: set[tuple[str, str, str]] = set()


def _warn_other_world(table: AcimTable, world: str) -> None:
    """One stderr line (once a process) when a thresholds file records that it was
    trained in another world than the trial's (files before the record say nothing)."""
    import sys

    trained = table.provenance.get("world")
    key = (table.source, str(trained), world)
    if not isinstance(trained, str) or trained == world or key in _WARNED:
        return
    _WARNED.add(key)
    print(f"ei-forage: warning: ACIM thresholds {table.source!r} were trained in the {trained!r} "
          f"world, this trial runs in {world!r}: its CCC bounds may not fit "
          f"(ei-forage acim-train --world ... makes a file for this world)", file=sys.stderr)


def _digest(table: AcimTable) -> str:
    """Both variants' bounds and methods (what changes a trial), not the provenance notes."""
    import hashlib

    body = {v: getattr(table, v).to_json() for v in sorted(set(VARIANTS.values()))}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()[:16]


def _factory(name: str):
    return lambda cfg, table: AcimSelector(name, table, cfg.acim, cfg.world.dt)


register(SelectorSpec("acim", _factory("acim"), label="ACIM", order=20, load=_load, digest=_digest))
register(SelectorSpec("acim-nofuel", _factory("acim-nofuel"), label="ACIM (no fuel)", order=21,
                      load=_load, digest=_digest))
