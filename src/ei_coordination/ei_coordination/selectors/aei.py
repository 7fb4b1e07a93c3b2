"""The aligned EI (``docs/aei.md``): stateless Q-learning exactly as ``ei``'s, whose
reward also counts what the event cost the robot met.

* ``aei``: R = -(EI + E_k), E_k estimated from the robot's own observation of the robot
  it met (``ei_coordination.aligned``: the tracker in the robot's memory record).  No new
  topic, no message from the other robot.
* ``aei-oracle`` (analysis only): the same reward with E_k from the other robot's true
  timeline in the simulator, information no robot has; it runs headless only, with the
  whole team in one batch, and its events also record the estimate ``aei`` would have used.
"""

from __future__ import annotations

from ei_coordination.aligned import window_ei
from ei_coordination.selectors.ei_learner import EISelector
from ei_coordination.selectors.registry import SelectorSpec, register
from ei_msgs_py.records import NO_METHOD, ConflictEvent


class AEISelector(EISelector):
    """``ei``'s learner with the aligned reward, E_k the robot's own estimate."""

    def other_ei(self, event: ConflictEvent) -> float:
        est = event.other_ei_estimate
        return 0.0 if est is None else est

    def observe(self, event: ConflictEvent) -> None:
        other = self.other_ei(event)
        event.other_ei = other
        event.reward = -(event.ei + other)
        super().observe(event)


class OracleSelector(AEISelector):
    """``aei`` with E_k from the simulator's timeline of the robot met (``bind``)."""

    batch = None

    def bind(self, batch) -> None:
        """The whole team's batch (headless): the timelines the oracle reads."""
        self.batch = batch

    def other_ei(self, event: ConflictEvent) -> float:
        return true_other_ei(self.batch, event)


def true_other_ei(batch, event: ConflictEvent) -> float:
    """E_k from robot k's true timeline (``event.other`` = k): its event active at the
    window's start c_j or the first to begin inside [c_j, close), clipped to the window,
    with its fuel cost pro rata over the clipped active interval (``docs/aei.md``)."""
    k, c_j, close = event.other, event.start_tick, event.next_start_tick
    if batch is None or not 0 <= k < len(batch.timelines):
        return 0.0
    tl = batch.timelines[k]
    found = None  # (start, active end or -1, next start or -1, C of the whole active part so far)
    cur = tl.current
    if cur is not None and cur.start_tick < close:
        end = cur.active_end_tick
        if end < 0 and batch.coord.method[k] == NO_METHOD:  # ended in compiled code, unsettled
            end = int(batch.coord.ended_tick[k])
        if end >= 0:
            fuel = cur.fuel_start - (cur.fuel_end if cur.active_end_tick >= 0
                                     else float(batch.coord.ended_fuel[k]))
        else:
            fuel = cur.fuel_start - float(batch.fuel_now[k]) if batch.fuel_now is not None else 0.0
        if (cur.start_tick <= c_j and (end < 0 or end > c_j)) or cur.start_tick >= c_j:
            found = (cur.start_tick, end, -1, tl.fuel_weight * max(0.0, fuel))
    for ev in reversed(tl.closed):  # the newest first; stop once before the window
        if ev.next_start_tick <= c_j and ev.active_end_tick <= c_j:
            break
        if ev.start_tick >= close:
            continue
        if (ev.start_tick <= c_j < ev.active_end_tick) or ev.start_tick >= c_j:
            found = (ev.start_tick, ev.active_end_tick, ev.next_start_tick, ev.c)
    if found is None:
        return 0.0
    start, end, nxt, c = found
    a = max(start, c_j)
    e = close if end < 0 else min(end, close)
    whole = (close if end < 0 else end) - start
    c_clipped = c * (e - a) / whole if whole > 0 and e > a else 0.0
    return window_ei(a, end, nxt, close, c_clipped)


def _factory(cls, name: str):
    def make(cfg, needs):
        lc = cfg.learning
        return cls(name, lc.rho, lc.gamma, lc.beta, lc.q_init, lc.beta_decay_s / cfg.world.dt)
    return make


register(SelectorSpec("aei", _factory(AEISelector, "aei"), label="AEI", order=12, tracks=True))
register(SelectorSpec("aei-oracle", _factory(OracleSelector, "aei-oracle"),
                      label="AEI oracle*", order=13, tracks=True, oracle=True))
