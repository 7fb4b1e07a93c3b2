"""The fixed-mix selector ``mix:METHOD=P,...`` (for analysis): each conflict draws its
method with fixed probabilities, e.g. ``mix:repel=0.9,noise=0.1``.

It learns nothing.  It answers "what would the team do if its robots used the methods in
these shares?" (a best-response check: at EI's own shares, which method gets the lower
EI?).  The weights name registered methods, each at most once, are finite and
non-negative, and sum to 1 (within 1e-6); anything else is a one-line refusal.
"""

from __future__ import annotations

import math
from bisect import bisect_right

from ei_coordination.ei import Timeline
from ei_coordination.selectors.registry import SelectorSpec, register_family
from ei_msgs_py.records import ConflictEvent, Method

PREFIX = "mix"
MAX_TEXT = 200  # characters of a mix's argument


def parse_weights(arg: str) -> tuple[tuple[Method, float], ...]:
    """``"repel=0.9,noise=0.1"`` -> ((REPEL, 0.9), (NOISE, 0.1)); ValueError (one line)
    for anything else."""
    if not arg or len(arg) > MAX_TEXT:
        raise ValueError(f"a mix is METHOD=P,... (at most {MAX_TEXT} characters), e.g. "
                         "mix:repel=0.9,noise=0.1")
    out: list[tuple[Method, float]] = []
    for part in arg.split(","):
        name, sep, value = part.partition("=")
        if not sep:
            raise ValueError(f"{part.strip()[:30]!r} is not METHOD=P")
        method = Method.parse(name.strip())  # ValueError naming the methods
        try:
            p = float(value)
        except ValueError:
            p = math.nan
        if not (math.isfinite(p) and p >= 0.0):
            raise ValueError(f"the weight of {method.label} must be a number >= 0, not {value.strip()[:30]!r}")
        if any(m == method for m, _ in out):
            raise ValueError(f"{method.label} is named twice")
        out.append((method, p))
    total = sum(p for _, p in out)
    if abs(total - 1.0) > 1e-6:
        raise ValueError(f"the weights must sum to 1, they sum to {total:g}")
    return tuple(out)


class MixSelector:
    def __init__(self, weights: tuple[tuple[Method, float], ...], name: str):
        self.methods = [m for m, _ in weights]
        self.cumulative: list[float] = []
        acc = 0.0
        for _, p in weights:
            acc += p
            self.cumulative.append(acc)
        self.name = name

    def choose(self, draw, tick: int, timeline: Timeline) -> Method:
        """One number of the robot's stream, against the cumulative weights."""
        u = draw() * self.cumulative[-1]
        return self.methods[min(bisect_right(self.cumulative, u), len(self.methods) - 1)]

    def observe(self, event: ConflictEvent) -> None:
        pass


def _make(name: str, arg: str) -> SelectorSpec:
    weights = parse_weights(arg)
    label = "Mix " + " ".join(f"{m.label[0].upper()}{p:g}" for m, p in weights)
    return SelectorSpec(name, lambda cfg, needs: MixSelector(weights, name), label=label, order=80)


register_family(PREFIX, _make)
