"""Coordination-method selectors: which method a robot uses at each conflict.

A selector sees only what the robot itself knows: its own timeline of conflict events
and its own random stream.  No selector ever sees another robot's choice (the paper's
no-communication assumption).

* ``FixedSelector``: always the same method (noise, aggression, repel).
* ``RandomSelector`` (RND): uniform at each conflict.
* ``EISelector`` (ei, ei-nofuel): stateless Q-learning with R = -EI (``learning.py``).
* ACIM lives in ``acim.py``.
"""

from __future__ import annotations

from typing import Callable, Protocol

from ei_msgs_py.records import ConflictEvent, Method

from ei_coordination.config import TrialConfig, selector_method
from ei_coordination.ei import Timeline
from ei_coordination.learning import StatelessQ

Draw = Callable[[], float]
METHODS = tuple(Method)
LABELS = tuple(m.label for m in METHODS)


class Selector(Protocol):
    name: str

    def choose(self, draw: Draw, tick: int, timeline: Timeline) -> Method:
        """The method for the conflict that begins at ``tick``."""

    def observe(self, event: ConflictEvent) -> None:
        """Event j has closed (its EI is known); learn from it, annotate it."""


class FixedSelector:
    def __init__(self, method: Method):
        self.method = method
        self.name = method.label

    def choose(self, draw: Draw, tick: int, timeline: Timeline) -> Method:
        return self.method

    def observe(self, event: ConflictEvent) -> None:
        pass


class RandomSelector:
    name = "rnd"

    def choose(self, draw: Draw, tick: int, timeline: Timeline) -> Method:
        return METHODS[min(int(draw() * len(METHODS)), len(METHODS) - 1)]

    def observe(self, event: ConflictEvent) -> None:
        pass


class EISelector:
    """The paper's learner: Q over methods, reward -EI, epsilon-greedy."""

    def __init__(self, name: str, rho: float, gamma: float, beta: float, q_init: float):
        self.name = name
        self.learner = StatelessQ(len(METHODS), rho, gamma, beta, q_init)

    def choose(self, draw: Draw, tick: int, timeline: Timeline) -> Method:
        u1, u2 = draw(), draw()
        return METHODS[self.learner.choose(u1, u2)]

    def observe(self, event: ConflictEvent) -> None:
        self.learner.update(int(event.method), event.reward)
        event.q = self.q_values()

    def q_values(self) -> dict[str, float]:
        return dict(zip(LABELS, self.learner.q.tolist()))


def make_selector(cfg: TrialConfig, thresholds: "object | None" = None) -> Selector:
    """The selector named by ``cfg.selector`` for one robot."""
    name = cfg.selector
    fixed = selector_method(name)
    if fixed is not None:
        return FixedSelector(fixed)
    if name == "rnd":
        return RandomSelector()
    if name in ("ei", "ei-nofuel"):
        lc = cfg.learning
        return EISelector(name, lc.rho, lc.gamma, lc.beta, lc.q_init)
    if name in ("acim", "acim-nofuel"):
        from ei_coordination.acim import AcimSelector, load_thresholds

        table = thresholds if thresholds is not None else load_thresholds(cfg.acim.thresholds_file, cfg.world.model)
        return AcimSelector(name, table, cfg.acim, cfg.world.dt)
    raise ValueError(f"unknown selector {name!r}")
