"""The summary of one trial: :class:`TrialSummary`, the one schema of ``ei-forage sim
--json``, ``ei-forage launch --json``, the ``/trial/summary`` message, a bag's report and
a sweep's results row.

One pure function builds it from what a trial produced (delivery ticks, closed
conflict events, fuel spent), so that the headless runner, the ROS 2 launcher and the
bag report compute it the same way; one function prints it.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Iterable

from ei_coordination.config import TrialConfig
from ei_msgs_py.records import ConflictEvent, Method

__all__ = ["FIELDS", "RECOMPUTED_FIELDS", "REGIME_FIELDS", "TrialSummary", "events_digest",
           "format_summary", "regime", "reported_checkpoints", "summarize", "to_json"]


@dataclass(frozen=True)
class TrialSummary:
    """What one trial did.  In a summary recomputed from a bag, the fields the bag cannot
    tell (its config lost, a checkpoint past the recorded end) are None."""

    seed: int | None
    robots: int
    selector: str | None
    cost: str | None
    duration_s: float | None
    pucks_delivered: int
    delivered_at: dict[str, int | None]  # checkpoint label (s) -> deliveries by then
    conflicts: int
    fuel_spent: float
    method_uses: dict[str, int]  # method label -> conflicts handled with it
    dead_robots: int
    events_digest: str
    # the regime (docs/world.md): the robots' summed active time over robots x duration;
    # events followed by another with no passive interval; events whose method timed out
    coordination_share: float | None = None
    reconflict_share: float | None = None
    timeout_share: float | None = None
    # the lock-in (docs/world.md): selections (one an event) per robot per minute; the
    # longest active interval; the share of robot-time inside active intervals over 60 s
    decisions_per_robot_min: float | None = None
    longest_event_s: float | None = None
    long_event_share: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def to_json(self) -> str:
        """The canonical JSON text (stable key order: byte-identical reruns)."""
        return json.dumps(self.to_dict(), sort_keys=True)


#: the summary's fields, in the order of :class:`TrialSummary`
FIELDS = tuple(f.name for f in fields(TrialSummary))
#: the fields a bag's report recomputes from the per-tick messages and checks against
#: the recorded summary (the rest describe the trial, not what happened in it)
RECOMPUTED_FIELDS = ("pucks_delivered", "delivered_at", "conflicts", "fuel_spent",
                     "method_uses", "dead_robots", "events_digest", "coordination_share",
                     "reconflict_share", "timeout_share", "decisions_per_robot_min",
                     "longest_event_s", "long_event_share")
#: the regime's and the lock-in's fields, as :func:`regime` computes them
REGIME_FIELDS = ("coordination_share", "reconflict_share", "timeout_share",
                 "decisions_per_robot_min", "longest_event_s", "long_event_share")
#: an event whose active interval is longer than this (s) counts in ``long_event_share``
LONG_EVENT_S = 60.0


def events_digest(events: Iterable[ConflictEvent]) -> str:
    """sha256 over the ordered conflict events: (robot, start tick, end tick, method)."""
    rows = sorted((e.start_tick, e.robot, e.active_end_tick, e.method.label) for e in events)
    ordered = [[r, s, t, m] for s, r, t, m in rows]
    return hashlib.sha256(json.dumps(ordered, separators=(",", ":")).encode()).hexdigest()


def method_uses(events: Iterable[ConflictEvent]) -> dict[str, int]:
    """How many of the events used each method (every method listed, in Method order)."""
    uses = {m.label: 0 for m in Method}
    for e in events:
        uses[e.method.label] += 1
    return uses


def regime(events: list[ConflictEvent], robots: int, ticks: int, dt: float) -> dict[str, float]:
    """How much the robots coordinate, and how locked in they are, from a trial's closed
    events (``ticks``: its length, of ``dt`` s each; an event whose next start is the
    trial's end is its robot's last):

    * ``coordination_share``: the active intervals summed over every robot, over
      robots x ticks (the paper's loose coordination: well below 1);
    * ``reconflict_share``: of all events, those followed by another of the same robot
      that starts the tick the first one ended (I_passive = 0, so EI = 1 exactly);
    * ``timeout_share``: of all events, those whose method reached its timeout
      (``robot.max_coordination_s``) at least once;
    * ``decisions_per_robot_min``: events (each begins with a selection) per robot per
      simulated minute;
    * ``longest_event_s``: the longest active interval of any robot, in s;
    * ``long_event_share``: the active intervals longer than :data:`LONG_EVENT_S`
      summed over every robot, over robots x ticks.

    Each is rounded to 6 decimals; a trial without events has 0.0 for each."""
    n = len(events)
    spans = [e.active_end_tick - e.start_tick for e in events]
    active = sum(spans)
    again = sum(1 for e in events if e.next_start_tick == e.active_end_tick and e.next_start_tick < ticks)
    timed = sum(1 for e in events if e.timeouts > 0)
    long_ticks = LONG_EVENT_S / dt
    robot_ticks = robots * ticks
    return {"coordination_share": round(active / robot_ticks, 6) if robot_ticks else 0.0,
            "reconflict_share": round(again / n, 6) if n else 0.0,
            "timeout_share": round(timed / n, 6) if n else 0.0,
            "decisions_per_robot_min": round(n / (robot_ticks * dt / 60.0), 6) if robot_ticks else 0.0,
            "longest_event_s": round(max(spans, default=0) * dt, 6),
            "long_event_share": (round(sum(t for t in spans if t > long_ticks) / robot_ticks, 6)
                                 if robot_ticks else 0.0)}


def reported_checkpoints(cfg: TrialConfig) -> dict[str, int]:
    """The checkpoints a trial reports (label in s -> tick), in time order: the
    configured ones within the trial, and the trial's last moment always (a 60 s trial
    of the paper's checkpoints 600 and 1200 reports 60)."""
    out = {label: tick for label, tick in cfg.checkpoint_ticks().items() if tick <= cfg.ticks}
    if cfg.ticks not in out.values():
        out.update(replace(cfg, checkpoints_s=(cfg.duration_s,)).checkpoint_ticks())
    return dict(sorted(out.items(), key=lambda kv: kv[1]))


def summarize(cfg: TrialConfig, seed: int, delivery_ticks: list[int],
              events: list[ConflictEvent], fuel_spent: float, dead_robots: int = 0) -> TrialSummary:
    checkpoints = reported_checkpoints(cfg)
    return TrialSummary(
        seed=seed,
        robots=cfg.robots,
        selector=cfg.selector,
        cost=cfg.cost.scenario,
        duration_s=cfg.duration_s,
        pucks_delivered=len(delivery_ticks),
        delivered_at={label: sum(1 for t in delivery_ticks if t <= tick)
                      for label, tick in checkpoints.items()},
        conflicts=len(events),
        fuel_spent=round(float(fuel_spent), 6),
        method_uses=method_uses(events),
        dead_robots=dead_robots,
        events_digest=events_digest(events),
        **regime(events, cfg.robots, cfg.ticks, cfg.world.dt),
    )


def to_json(summary: TrialSummary) -> str:
    """The canonical JSON text of a summary (:meth:`TrialSummary.to_json`)."""
    return summary.to_json()


def format_summary(s: TrialSummary, *, unknown: str | None = None) -> str:
    """The summary as ``ei-forage sim`` prints it.  ``unknown`` (the report gives "?")
    stands for what a bag could not tell; without it, checkpoints not reached are left
    out (a trial shorter than a checkpoint)."""
    def show(v, fmt: str = "") -> str:
        return unknown if v is None else format(v, fmt)

    if unknown is None:
        at = ", ".join(f"{k} s: {v}" for k, v in s.delivered_at.items() if v is not None)
    else:
        at = ", ".join(f"{k} s: {show(v)}" for k, v in s.delivered_at.items())
    uses = ", ".join(f"{k} {v}" for k, v in s.method_uses.items())
    return (f"{s.robots} robots, selector {show(s.selector)}, cost {show(s.cost)}, "
            f"{show(s.duration_s, 'g')} s, seed {show(s.seed)}\n"
            f"  pucks delivered: {s.pucks_delivered}" + (f" ({at})" if at else "") + "\n"
            f"  conflicts: {s.conflicts} ({uses})\n"
            + (f"  coordinating: {100 * s.coordination_share:.1f} % of robot-time; events with "
               f"no passive interval {100 * s.reconflict_share:.1f} %, timed out "
               f"{100 * s.timeout_share:.1f} %\n" if s.coordination_share is not None else "") +
            (f"  decisions: {s.decisions_per_robot_min:.2f} a robot-minute; longest event "
             f"{s.longest_event_s:.1f} s; {100 * s.long_event_share:.1f} % of robot-time in "
             f"events over {LONG_EVENT_S:g} s\n" if s.decisions_per_robot_min is not None else "") +
            f"  fuel spent: {s.fuel_spent:.1f}, robots out of fuel: {s.dead_robots}\n"
            f"  events digest: {s.events_digest[:16]}...")
