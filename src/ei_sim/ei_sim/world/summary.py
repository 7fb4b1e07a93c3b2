"""The summary of one trial: the fields of ``ei-forage sim --json``.

One pure function builds it from what a trial produced (delivery ticks, closed
conflict events, fuel spent), so that the headless runner, the ROS 2 launcher and the
bag report compute it the same way.
"""

from __future__ import annotations

import hashlib
import json
from typing import Iterable

from ei_coordination.config import TrialConfig
from ei_msgs_py.records import ConflictEvent, Method


def events_digest(events: Iterable[ConflictEvent]) -> str:
    """sha256 over the ordered conflict events: (robot, start tick, end tick, method)."""
    rows = sorted((e.start_tick, e.robot, e.active_end_tick, e.method.label) for e in events)
    ordered = [[r, s, t, m] for s, r, t, m in rows]
    return hashlib.sha256(json.dumps(ordered, separators=(",", ":")).encode()).hexdigest()


def summarize(cfg: TrialConfig, seed: int, delivery_ticks: list[int],
              events: list[ConflictEvent], fuel_spent: float, dead_robots: int = 0) -> dict:
    checkpoints = cfg.checkpoint_ticks()
    uses = {m.label: 0 for m in Method}
    for e in events:
        uses[e.method.label] += 1
    return {
        "seed": seed,
        "robots": cfg.robots,
        "selector": cfg.selector,
        "cost": cfg.cost.scenario,
        "duration_s": cfg.duration_s,
        "pucks_delivered": len(delivery_ticks),
        # a checkpoint past the end of the trial was not reached: null
        "delivered_at": {label: (sum(1 for t in delivery_ticks if t <= tick) if tick <= cfg.ticks else None)
                         for label, tick in checkpoints.items()},
        "conflicts": len(events),
        "fuel_spent": round(float(fuel_spent), 6),
        "method_uses": uses,
        "dead_robots": dead_robots,
        "events_digest": events_digest(events),
    }


def to_json(summary: dict) -> str:
    """The canonical JSON text of a summary (stable key order: byte-identical reruns)."""
    return json.dumps(summary, sort_keys=True)
