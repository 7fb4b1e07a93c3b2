"""Randomized anonymous matching of stateless Q-learners (Section V-C of the paper).

The paper's argument for EI is not that two robots learn an equilibrium of their
conflict game (Q-learning need not converge in a repeated two-player game) but that a
*population* of anonymous learners, randomly paired at each conflict, does: the share of
agents playing each method approaches the (possibly mixed) Nash equilibrium even though
each agent is greedy about its own Q-values.  This module simulates that process so the
claim can be checked on any matrix game, including one estimated from a trial.

Each agent is the paper's learner: Q(a) <- Q(a) + rho (R - gamma Q(a)) on the method a it
just used, with R the (noisy) payoff of the match, and an epsilon-greedy choice with
exploration rate beta (ties between greedy actions broken uniformly at random).  A round
pairs every agent once, uniformly at random, and nobody sees who the opponent was.

Two designs, because what the shares should be compared with depends on the roles:

* **two populations** (:func:`run_two_population`): a bimatrix game between two roles
  (row, column), as in matching pennies.  One population per role; each round every
  row agent meets a random column agent.  The pair (row shares, column shares) is
  compared with the game's equilibria (x, y).
* **one population** (:func:`run_one_population`): a symmetric game (column payoffs =
  row payoffs transposed), which is what conflicts between anonymous robots with no
  roles are, and what :mod:`ei_sim.experiments.game.empirical` builds.  Every agent meets a
  random other agent of the same population, so the population's shares can only be a
  *symmetric* equilibrium (x, x); they are compared with those.

:func:`run_matching` picks one population for symmetric games and two otherwise.

Shares oscillate around a mixed equilibrium rather than settling on it (each agent is
greedy, so the population over- and under-shoots), so comparisons use the time average
of the shares over the last part of the run (``average_fraction``).  Exploration keeps
every action's share at least beta / k (k actions): an equilibrium outside that band, a
pure one in particular, is unreachable, which :func:`exploration_floor` quantifies.

Randomness: every run takes an explicit seed, turned into a ``numpy.random.Generator``
through ``numpy.random.SeedSequence``; nothing touches the global RNG.

Speed: the rounds run in a compiled loop (numba, which draws from the same Generator
with NumPy's own algorithms), number for number the numpy loop it replaced
(``tests/test_matching.py`` keeps that loop as the specification): its numpy calls cost
45-70 us of interpreter a round, 3.2-5.1 s of the nine runs a game report makes, against
0.6-0.85 s compiled (docs/benchmarks.md, "The game's anonymous matching compiled").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
from numba import njit

from ei_sim.experiments.game.matrix import (
    Equilibrium,
    EquilibriumSet,
    GameError,
    MatrixGame,
    symmetric_equilibria,
)
from ei_coordination.learning import q_step

#: bounds on a matching run, so that any accepted one ends in seconds and fits in memory
MAX_POPULATION = 100_000
MAX_ROUNDS = 1_000_000
MAX_AGENT_ROUNDS = 20_000_000  # about 12 s here (1.7e6 agent-rounds a second)


@dataclass(frozen=True)
class MatchingParams:
    """Parameters of a matching run.  The paper gives no values; these are ours.

    ``population`` is the number of agents per population (per role in the two-population
    design; it must be even in the one-population design so everyone is paired).
    ``noise_sd`` is the standard deviation of Gaussian noise added to each payoff, in
    payoff units.  ``q_init`` is every agent's initial Q-value; ``None`` (default) means
    the game's largest payoff, an optimistic start that makes each agent try every
    action.  A pessimistic start (below the payoffs) freezes the population near its
    random initial split when rho and beta are small, because an action an agent never
    played keeps its low initial value.  ``average_fraction`` is the final part of the run
    that is averaged.
    """

    population: int = 100
    rounds: int = 8000
    rho: float = 0.01
    gamma: float = 1.0
    beta: float = 0.02
    noise_sd: float = 0.1
    q_init: float | None = None
    average_fraction: float = 0.5

    def __post_init__(self) -> None:
        checks = [
            (2 <= self.population <= MAX_POPULATION,
             f"population must be in [2, {MAX_POPULATION}], got {str(self.population)[:40]}"),
            (1 <= self.rounds <= MAX_ROUNDS,
             f"rounds must be in [1, {MAX_ROUNDS}], got {str(self.rounds)[:40]}"),
            (self.population * self.rounds <= MAX_AGENT_ROUNDS,
             f"population x rounds must be at most {MAX_AGENT_ROUNDS:.0e} (a few seconds)"),
            (0.0 < self.rho <= 1.0, f"rho must be in (0, 1], got {self.rho}"),
            (self.gamma > 0.0, f"gamma must be > 0, got {self.gamma}"),
            (0.0 <= self.beta <= 1.0, f"beta must be in [0, 1], got {self.beta}"),
            (self.noise_sd >= 0.0, f"noise sd must be >= 0, got {self.noise_sd}"),
            (self.q_init is None or math.isfinite(self.q_init),
             f"q_init must be finite, got {self.q_init}"),
            (0.0 < self.average_fraction <= 1.0,
             f"average fraction must be in (0, 1], got {self.average_fraction}"),
        ]
        for ok, msg in checks:
            if not ok:
                raise GameError(msg)


@dataclass(frozen=True)
class MatchingResult:
    """Shares of each action per round, and the agents' final Q-values.

    ``row_shares[t, a]`` is the fraction of row-role agents (or of the single population)
    that *played* a in round t, exploration included; ``col_shares`` likewise for the
    column role (the same array in the one-population design).
    """

    mode: str  # "one-population" | "two-population"
    row_shares: np.ndarray
    col_shares: np.ndarray
    q_row: np.ndarray
    q_col: np.ndarray
    params: MatchingParams
    seed: int

    def average(self, fraction: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Time-averaged (row, column) shares over the last ``fraction`` of the rounds."""
        f = self.params.average_fraction if fraction is None else fraction
        start = int(round(self.row_shares.shape[0] * (1.0 - f)))
        start = min(start, self.row_shares.shape[0] - 1)
        return self.row_shares[start:].mean(axis=0), self.col_shares[start:].mean(axis=0)

    def fluctuation(self, fraction: float | None = None) -> float:
        """Largest standard deviation of a share over the averaged window: how far the
        population hovers around its average."""
        f = self.params.average_fraction if fraction is None else fraction
        start = min(int(round(self.row_shares.shape[0] * (1.0 - f))), self.row_shares.shape[0] - 1)
        return float(max(self.row_shares[start:].std(axis=0).max(),
                         self.col_shares[start:].std(axis=0).max()))


def make_rng(seed: int | np.random.SeedSequence) -> np.random.Generator:
    """A Generator from an explicit seed, via SeedSequence (never the global RNG)."""
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(int(seed))
    return np.random.default_rng(ss)


def _noise_matrices(game: MatrixGame, noise: float | tuple[np.ndarray, np.ndarray] | None,
                    params: MatchingParams) -> tuple[np.ndarray, np.ndarray]:
    """Per-cell payoff noise sd for the row and the column player."""
    if noise is None:
        noise = params.noise_sd
    if isinstance(noise, tuple):
        r, c = (np.broadcast_to(np.asarray(x, dtype=float), game.shape) for x in noise)
    else:
        r = c = np.full(game.shape, float(noise))
    if np.any(~np.isfinite(r)) or np.any(r < 0) or np.any(~np.isfinite(c)) or np.any(c < 0):
        raise GameError("payoff noise sd must be finite and >= 0")
    return r, c


def _q0(game: MatrixGame, params: MatchingParams) -> float:
    """Initial Q-value: the given one, or optimistic (the largest payoff of the game)."""
    if params.q_init is not None:
        return float(params.q_init)
    return float(max(game.row.max(), game.col.max()))


@njit(cache=True)
def _choose(q, beta, rng, out):
    """Epsilon-greedy actions for every agent into ``out``: greedy with ties broken at
    random, a uniformly random action with probability beta.  The draws, in this order:
    a uniform per agent and action (the greedy tie-break), a uniform per agent (explore?),
    an action per agent (the random one), all of them whatever the outcome."""
    n, k = q.shape
    u = rng.random((n, k))
    explore = rng.random(n)
    pick = rng.integers(0, k, size=n)
    for i in range(n):
        if explore[i] < beta:
            out[i] = pick[i]
            continue
        top = q[i, 0]
        for a in range(1, k):
            top = max(top, q[i, a])
        best, best_u = 0, -2.0
        for a in range(k):  # the largest draw among the greedy actions, the first on a tie
            v = u[i, a] if q[i, a] >= top else -1.0
            if v > best_u:
                best, best_u = a, v
        out[i] = best


@njit(cache=True)
def _shares(actions, out):
    """Each action's share of ``actions`` into ``out``."""
    out[:] = 0.0
    for a in actions:
        out[a] += 1.0
    out /= actions.size


@njit(cache=True)
def _two_population(row, col, sd_r, sd_c, q_r, q_c, rounds, beta, rho, gamma, rng):
    """The two-population loop (:func:`run_two_population`), compiled: (row shares,
    column shares) per round; ``q_r``, ``q_c`` are updated in place."""
    big, m = q_r.shape
    n = q_c.shape[1]
    rows, cols = np.empty((rounds, m)), np.empty((rounds, n))
    a_r, a_c = np.empty(big, np.int64), np.empty(big, np.int64)
    for t in range(rounds):
        _choose(q_r, beta, rng, a_r)
        _choose(q_c, beta, rng, a_c)
        partner = rng.permutation(big)  # row agent i meets column agent partner[i]
        z_r = rng.standard_normal(big)
        z_c = rng.standard_normal(big)
        for i in range(big):
            j = partner[i]
            a, b = a_r[i], a_c[j]
            q_r[i, a] = q_step(q_r[i, a], row[a, b] + sd_r[a, b] * z_r[i], rho, gamma)
            q_c[j, b] = q_step(q_c[j, b], col[a, b] + sd_c[a, b] * z_c[i], rho, gamma)
        _shares(a_r, rows[t])
        _shares(a_c, cols[t])
    return rows, cols


@njit(cache=True)
def _one_population(row, sd, q, rounds, beta, rho, gamma, rng):
    """The one-population loop (:func:`run_one_population`), compiled: the shares per
    round; ``q`` is updated in place."""
    big, k = q.shape
    half = big // 2
    shares = np.empty((rounds, k))
    act = np.empty(big, np.int64)
    for t in range(rounds):
        _choose(q, beta, rng, act)
        perm = rng.permutation(big)  # perm[i] meets perm[half + i]
        z_a = rng.standard_normal(half)
        z_b = rng.standard_normal(half)
        for i in range(half):
            ia, ib = perm[i], perm[half + i]
            a, b = act[ia], act[ib]
            q[ia, a] = q_step(q[ia, a], row[a, b] + sd[a, b] * z_a[i], rho, gamma)
            q[ib, b] = q_step(q[ib, b], row[b, a] + sd[b, a] * z_b[i], rho, gamma)
        _shares(act, shares[t])
    return shares


def run_two_population(game: MatrixGame, params: MatchingParams = MatchingParams(),
                       seed: int = 0, noise=None) -> MatchingResult:
    """Row-role and column-role populations of ``params.population`` agents each; every
    round each row agent meets one column agent drawn by a random permutation."""
    m, n = game.shape
    big = params.population
    sd_r, sd_c = _noise_matrices(game, noise, params)
    q_r = np.full((big, m), _q0(game, params))
    q_c = np.full((big, n), _q0(game, params))
    rows, cols = _two_population(_f64(game.row), _f64(game.col), _f64(sd_r), _f64(sd_c), q_r,
                                 q_c, params.rounds, float(params.beta), float(params.rho),
                                 float(params.gamma), make_rng(seed))
    return MatchingResult("two-population", rows, cols, q_r, q_c, params, int(seed))


def run_one_population(game: MatrixGame, params: MatchingParams = MatchingParams(),
                       seed: int = 0, noise=None) -> MatchingResult:
    """One population of ``params.population`` agents playing a symmetric game; every
    round a random permutation splits it into pairs, each agent scoring the row payoff
    of (own action, partner's action)."""
    if not game.is_symmetric(tol=1e-9):
        raise GameError("one-population matching needs a symmetric game (column payoffs = "
                        "row payoffs transposed); use two populations for this game")
    if params.population % 2:
        raise GameError(f"one-population matching pairs everyone: population must be even, "
                        f"got {params.population}")
    k = game.shape[0]
    sd, _ = _noise_matrices(game, noise, params)
    q = np.full((params.population, k), _q0(game, params))
    shares = _one_population(_f64(game.row), _f64(sd), q, params.rounds, float(params.beta),
                             float(params.rho), float(params.gamma), make_rng(seed))
    return MatchingResult("one-population", shares, shares, q, q, params, int(seed))


def _f64(a: np.ndarray) -> np.ndarray:
    """A C-contiguous float64 copy of a payoff or noise matrix: one compiled signature."""
    return np.ascontiguousarray(a, dtype=np.float64)


def run_matching(game: MatrixGame, params: MatchingParams = MatchingParams(), seed: int = 0,
                 noise=None, mode: str = "auto") -> MatchingResult:
    """One population for a symmetric game, two otherwise (``mode`` = ``"auto"``), or the
    design named by ``mode`` (``"one"`` / ``"two"``)."""
    if mode == "auto":
        mode = "one" if game.is_symmetric(tol=1e-9) else "two"
    if mode == "one":
        return run_one_population(game, params, seed, noise)
    if mode == "two":
        return run_two_population(game, params, seed, noise)
    raise GameError(f"unknown matching mode {mode!r}; expected auto, one or two")


# -------------------------------------------------------------- comparison


@dataclass(frozen=True)
class Comparison:
    """Time-averaged shares against the nearest comparable equilibrium."""

    row_average: np.ndarray
    col_average: np.ndarray
    equilibrium: Equilibrium | None
    index: int  # index of that equilibrium in the list given, -1 if none
    distance: float  # max-norm distance of the averaged shares to it
    fluctuation: float
    floor: float  # the distance exploration alone forces (see exploration_floor)

    def to_json(self) -> dict:
        return {"row_average": [float(v) for v in self.row_average],
                "col_average": [float(v) for v in self.col_average],
                "equilibrium": self.equilibrium.to_json() if self.equilibrium else None,
                "equilibrium_index": self.index, "distance": self.distance,
                "fluctuation": self.fluctuation, "exploration_floor": self.floor}


def comparable_equilibria(result_mode: str, eqs: Sequence[Equilibrium]) -> list[int]:
    """Indices of the equilibria a population state can be: symmetric ones for one
    population (every agent faces the same mixture), all of them for two."""
    if result_mode == "one-population":
        sym = {id(e) for e in symmetric_equilibria(eqs)}
        return [i for i, e in enumerate(eqs) if id(e) in sym]
    return list(range(len(eqs)))


def exploration_floor(eq: Equilibrium, beta: float) -> float:
    """Smallest max-norm distance to ``eq`` that shares played with exploration rate beta
    can have: every share of k actions is at least beta / k and at most 1 - beta + beta / k."""
    def floor(p: np.ndarray) -> float:
        k = p.size
        lo, hi = beta / k, 1.0 - beta + beta / k
        return float(max(0.0, np.max(lo - p), np.max(p - hi)))
    return max(floor(eq.row), floor(eq.col))


def compare(result: MatchingResult, eqs: EquilibriumSet | Sequence[Equilibrium],
            fraction: float | None = None) -> Comparison:
    """The averaged shares and the nearest comparable equilibrium (max-norm)."""
    eqs = list(eqs)
    x, y = result.average(fraction)
    best, best_i, best_d = None, -1, float("inf")
    for i in comparable_equilibria(result.mode, eqs):
        e = eqs[i]
        d = float(max(np.max(np.abs(x - e.row)), np.max(np.abs(y - e.col))))
        if d < best_d:
            best, best_i, best_d = e, i, d
    floor = exploration_floor(best, result.params.beta) if best is not None else float("nan")
    return Comparison(x, y, best, best_i, best_d if best is not None else float("nan"),
                      result.fluctuation(fraction), floor)


@dataclass(frozen=True)
class SweepRow:
    """Distances to the nearest comparable equilibrium over seeds, at one beta."""

    beta: float
    distances: tuple[float, ...]
    floor: float
    mean_row_average: np.ndarray

    @property
    def mean(self) -> float:
        return float(np.mean(self.distances))

    @property
    def worst(self) -> float:
        return float(np.max(self.distances))

    def to_json(self) -> dict:
        return {"beta": self.beta, "mean_distance": self.mean, "max_distance": self.worst,
                "exploration_floor": self.floor,
                "mean_row_average": [float(v) for v in self.mean_row_average],
                "n_seeds": len(self.distances)}


def run_seeds(game: MatrixGame, eqs: Sequence[Equilibrium], params: MatchingParams,
              seeds: Sequence, noise=None, mode: str = "auto") -> list[Comparison]:
    """One comparison per seed (the replicate axis)."""
    return [compare(run_matching(game, params, s, noise, mode), eqs) for s in seeds]


def exploration_sweep(game: MatrixGame, eqs: Sequence[Equilibrium], params: MatchingParams,
                      betas: Sequence[float], seeds: Sequence, noise=None,
                      mode: str = "auto") -> list[SweepRow]:
    """How far the population ends from equilibrium as exploration grows: where the
    paper's population-convergence argument stops holding."""
    rows = []
    for beta in betas:
        comps = run_seeds(game, eqs, replace(params, beta=float(beta)), seeds, noise, mode)
        floor = max((c.floor for c in comps), default=float("nan"))
        rows.append(SweepRow(float(beta), tuple(c.distance for c in comps), floor,
                             np.mean([c.row_average for c in comps], axis=0)))
    return rows
