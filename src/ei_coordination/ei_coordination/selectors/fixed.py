"""The fixed-method selectors ``noise``, ``aggression`` and ``repel``: always the same method."""

from __future__ import annotations

from ei_coordination.ei import Timeline
from ei_coordination.selectors.registry import SelectorSpec, register
from ei_msgs_py.records import ConflictEvent, Method


class FixedSelector:
    def __init__(self, method: Method):
        self.method = method
        self.name = method.label

    def choose(self, draw, tick: int, timeline: Timeline) -> Method:
        return self.method

    def observe(self, event: ConflictEvent) -> None:
        pass


def _factory(method: Method):
    return lambda cfg, needs: FixedSelector(method)


for _order, _method in enumerate(Method):
    register(SelectorSpec(_method.label, _factory(_method), label=_method.label.capitalize(),
                          order=40 + _order))
