"""Stateless Q-learning, exactly the paper's rule (Sec. III-B).

    Q(a) <- Q(a) + rho * (R - gamma * Q(a)),   R = -EI of the event that just ended

with epsilon-greedy choice at exploration rate beta.  Random numbers come in from the
caller (two uniforms per choice, always two, so the stream consumption does not depend
on the outcome).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable


@register_jitable
def q_step(q, reward, rho: float, gamma: float):
    """The rule itself, Q + rho (R - gamma Q), on floats: a plain function for the
    selectors, and callable from a compiled kernel (the population of
    :mod:`ei_sim.experiments.game.matching`)."""
    return q + rho * (reward - gamma * q)


class StatelessQ:
    def __init__(self, n_actions: int, rho: float, gamma: float, beta: float, q_init: float = 0.0):
        self.q = np.full(n_actions, float(q_init))
        self.rho = rho
        self.gamma = gamma
        self.beta = beta

    def update(self, action: int, reward: float) -> None:
        q = float(self.q[action])  # Python floats: the same IEEE arithmetic, less overhead
        self.q[action] = q_step(q, reward, self.rho, self.gamma)

    def choose(self, u_explore: float, u_pick: float) -> int:
        """Epsilon-greedy: with probability beta a uniform action, else a greedy one
        (ties broken uniformly with the same second number)."""
        q = self.q.tolist()  # three floats: plain Python beats numpy calls here
        n = len(q)
        if u_explore < self.beta:
            return min(int(u_pick * n), n - 1)
        top = max(q)
        if q.count(top) == 1:
            return q.index(top)
        best = [a for a, v in enumerate(q) if v == top]
        return best[min(int(u_pick * len(best)), len(best) - 1)]
