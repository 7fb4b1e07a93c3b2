"""The Effectiveness Index and the per-robot conflict-event timeline (paper, III-B).

For conflict event j of a robot, with c_j its start, t_j the end of its active
interval and c_{j+1} the start of the next event (or the end of the trial):

    I_active  = t_j - c_j
    I_passive = c_{j+1} - t_j
    C         = weight * fuel spent in [c_j, t_j)       (eq. 1, by the robot's own gauge)
    ACC       = I_active + C                             (eq. 2)
    EI        = ACC / (I_active + I_passive)             (eq. 3)

Event j's EI is therefore known only when event j+1 begins (or the trial ends).
"""

from __future__ import annotations

from dataclasses import dataclass

from ei_msgs_py.records import ConflictEvent, Method


def active_coordination_cost(i_active: float, c: float) -> float:
    """ACC, eq. (2)."""
    return i_active + c


def ei_formula(i_active, i_passive, c):
    """Eq. (3) itself, EI = (I^a + C) / (I^a + I^p): on floats or elementwise on arrays
    (the game analysis, :func:`ei_sim.experiments.game.matrix.effectiveness_index`)."""
    return active_coordination_cost(i_active, c) / (i_active + i_passive)


def effectiveness_index(i_active: float, i_passive: float, c: float) -> float:
    """EI, eq. (3): the resource-spending velocity of one conflict event."""
    if i_active + i_passive <= 0:
        raise ValueError("a conflict event must last at least one tick")
    return ei_formula(i_active, i_passive, c)


@dataclass(slots=True)
class _Open:
    index: int
    method: Method
    other: int
    start_tick: int
    fuel_start: float
    active_end_tick: int = -1
    fuel_end: float = 0.0
    timeouts: int = 0


class Timeline:
    """One robot's conflict events; closes event j when event j+1 starts."""

    def __init__(self, robot: int, dt: float, fuel_weight: float, selector: str = ""):
        self.robot = robot
        self.dt = dt
        self.fuel_weight = fuel_weight
        self.selector = selector
        self.closed: list[ConflictEvent] = []
        self.current: _Open | None = None
        self.count = 0

    @property
    def active(self) -> bool:
        return self.current is not None and self.current.active_end_tick < 0

    def start(self, tick: int, other: int, fuel: float, method: Method = Method.NOISE) -> ConflictEvent | None:
        """A new conflict begins at ``tick``; returns the event it closes, if any.

        The method may be set afterwards (``current.method``): a selector chooses it
        after the previous event has been closed and learned from."""
        prev = self._close(tick)
        self.current = _Open(self.count, method, other, tick, fuel)
        self.count += 1
        return prev

    def end_active(self, tick: int, fuel: float, timeouts: int = 0) -> None:
        """The method finished at ``tick`` (having reached its timeout ``timeouts`` times
        in the event): the passive interval begins."""
        cur = self.current
        if cur is None or cur.active_end_tick >= 0:
            raise RuntimeError("end_active without an active conflict event")
        cur.active_end_tick = tick
        cur.fuel_end = fuel
        cur.timeouts = timeouts

    def finish(self, tick: int, fuel: float, timeouts: int = 0) -> ConflictEvent | None:
        """The trial ends at ``tick``: close the last event (ending it first if active,
        its method having reached its timeout ``timeouts`` times)."""
        if self.active:
            self.end_active(tick, fuel, timeouts)
        return self._close(tick)

    def _close(self, next_start: int) -> ConflictEvent | None:
        cur = self.current
        if cur is None:
            return None
        if cur.active_end_tick < 0:
            raise RuntimeError("a new conflict cannot start while the robot is still coordinating")
        fuel = max(0.0, cur.fuel_start - cur.fuel_end)
        ev = ConflictEvent(robot=self.robot, index=cur.index, method=cur.method, other=cur.other,
                           start_tick=cur.start_tick, active_end_tick=cur.active_end_tick,
                           next_start_tick=next_start, fuel=fuel, c=self.fuel_weight * fuel,
                           dt=self.dt, selector=self.selector, timeouts=cur.timeouts)
        ev.ei = effectiveness_index(ev.i_active, ev.i_passive, ev.c)
        ev.reward = -ev.ei
        self.current = None
        self.closed.append(ev)
        return ev
