"""The paper's learner (``ei``, ``ei-nofuel``): Q over methods, reward -EI, epsilon-greedy
(:mod:`ei_coordination.learning`).  ``ei-nofuel`` leaves fuel out of its events' EI cost."""

from __future__ import annotations

from ei_coordination.ei import Timeline
from ei_coordination.learning import StatelessQ
from ei_coordination.selectors.registry import SelectorSpec, register
from ei_msgs_py.records import ConflictEvent, Method


class EISelector:
    """The paper's learner: Q over methods (every registered one), reward -EI,
    epsilon-greedy."""

    def __init__(self, name: str, rho: float, gamma: float, beta: float, q_init: float,
                 beta_halving_ticks: float = 0.0):
        self.name = name
        self.methods = tuple(Method)
        self.labels = tuple(m.label for m in self.methods)
        self.learner = StatelessQ(len(self.methods), rho, gamma, beta, q_init)
        self.beta0 = beta
        self.halving = beta_halving_ticks  # learning.beta_decay_s in ticks; 0: constant beta

    def choose(self, draw, tick: int, timeline: Timeline) -> Method:
        u1, u2 = draw(), draw()
        if self.halving:  # a decaying exploration rate: beta halves every beta_decay_s
            self.learner.beta = self.beta0 * 0.5 ** (tick / self.halving)
        return self.methods[self.learner.choose(u1, u2)]

    def observe(self, event: ConflictEvent) -> None:
        self.learner.update(int(event.method), event.reward)
        event.q = self.q_values()

    def q_values(self) -> dict[str, float]:
        return dict(zip(self.labels, self.learner.q.tolist()))


def _factory(name: str):
    def make(cfg, needs) -> EISelector:
        lc = cfg.learning
        return EISelector(name, lc.rho, lc.gamma, lc.beta, lc.q_init, lc.beta_decay_s / cfg.world.dt)
    return make


register(SelectorSpec("ei", _factory("ei"), label="EI", order=10))
register(SelectorSpec("ei-nofuel", _factory("ei-nofuel"), label="EI (no fuel)", order=11,
                      fuel_in_ei=False))
