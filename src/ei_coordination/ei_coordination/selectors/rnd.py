"""RND: a method drawn uniformly at each conflict, from the robot's own stream."""

from __future__ import annotations

from ei_coordination.ei import Timeline
from ei_coordination.selectors.registry import SelectorSpec, register
from ei_msgs_py.records import ConflictEvent, Method


class RandomSelector:
    """Uniform over every registered method."""

    name = "rnd"

    def __init__(self):
        self.methods = tuple(Method)

    def choose(self, draw, tick: int, timeline: Timeline) -> Method:
        k = len(self.methods)
        return self.methods[min(int(draw() * k), k - 1)]

    def observe(self, event: ConflictEvent) -> None:
        pass


register(SelectorSpec("rnd", lambda cfg, needs: RandomSelector(), label="RND", order=30))
