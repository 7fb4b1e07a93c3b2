"""Coordination-method selectors: which method a robot uses at each conflict.

A selector sees only what the robot itself knows: its own timeline of conflict events
and its own random stream.  No selector ever sees another robot's choice (the paper's
no-communication assumption).

One module a selector, each registering itself (:mod:`.registry`): :mod:`.fixed`
(noise, aggression, repel: always the same method), :mod:`.rnd` (RND: uniform at each
conflict), :mod:`.ei_learner` (ei, ei-nofuel: the paper's stateless Q-learning with
R = -EI) and :mod:`.acim` (acim, acim-nofuel: offline-learned CCC thresholds).
"""

from __future__ import annotations

from typing import Callable, Protocol

from ei_coordination.ei import Timeline
from ei_coordination.selectors.registry import SelectorSpec, get, load_needs, names, register, specs
from ei_msgs_py.records import ConflictEvent, Method

__all__ = ["Draw", "Selector", "SelectorSpec", "get", "load_needs", "make_selector", "names",
           "register", "specs"]

Draw = Callable[[], float]


class Selector(Protocol):
    name: str

    def choose(self, draw: Draw, tick: int, timeline: Timeline) -> Method:
        """The method for the conflict that begins at ``tick``."""

    def observe(self, event: ConflictEvent) -> None:
        """Event j has closed (its EI is known); learn from it, annotate it."""


def make_selector(cfg, needs: object | None = None) -> Selector:
    """The selector named by ``cfg.selector`` for one robot (``needs``: what the
    selector's ``load`` returned, loaded here when not given)."""
    spec = get(cfg.selector)
    if spec is None:
        raise ValueError(f"unknown selector {cfg.selector!r}")
    if needs is None and spec.load is not None:
        needs = spec.load(cfg)
    return spec.factory(cfg, needs)
