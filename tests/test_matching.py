"""Anonymous random matching of stateless Q-learners (Section V-C).

Tolerances.  The distances below are max-norm distances between the population's shares,
time-averaged over the last half of the run, and the nearest comparable equilibrium.
They were derived, not tuned: ``python scripts/plot_matching.py --measure 50`` runs 50
seeds (100..149, disjoint from the seeds used here) with the CLI defaults and reports

* matching pennies (two populations): mean 0.0037, sd 0.0025, max 0.0097;
* the empirical mixed game (one population): mean 0.0617, sd 0.0035, max 0.0700.

Each tolerance is that maximum plus three standard deviations, rounded up to the next
0.01: 0.02 and 0.09.  The empirical game's distance is mostly a systematic bias (the
learners under-play the high-variance method, see docs/game.md), which
``test_bias_shrinks_with_the_learning_rate`` pins down rather than hides.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from ei_sim.experiments.game import empirical as emp
from ei_sim.experiments.game import matrix as gm
from ei_sim.experiments.game import matching as mt

TOL_MATCHING_PENNIES = 0.02
TOL_EMPIRICAL_MIXED = 0.09
TEST_SEEDS = (0, 1, 2, 3, 4)

MATCHING_PENNIES = gm.MatrixGame([[1, -1], [-1, 1]], [[-1, 1], [1, -1]])
PD = gm.MatrixGame.symmetric([[3, 0], [5, 1]])
COORDINATION = gm.MatrixGame.symmetric([[2, 0], [0, 1]])
STAG_HUNT = gm.MatrixGame.symmetric([[4, 0], [3, 3]])


@pytest.fixture(scope="module")
def empirical_mixed():
    """The empirical game of a synthetic trial (the same one the measurement used)."""
    lines = [json.dumps(e) for e in emp.synthetic_events(
        emp.EXAMPLE_MIXED_EI_TABLE, n_robots=12, n_rounds=300, seed=1)]
    eg = emp.build_empirical([emp.parse_events(lines, "synthetic")])
    sd = eg.payoff_sd()
    return eg.ei_game(), (sd, sd.T)


def test_same_seed_same_run_and_no_global_rng():
    state = np.random.get_state()[1].copy()
    p = mt.MatchingParams(population=20, rounds=200)
    a = mt.run_matching(MATCHING_PENNIES, p, seed=3)
    b = mt.run_matching(MATCHING_PENNIES, p, seed=3)
    c = mt.run_matching(MATCHING_PENNIES, p, seed=4)
    np.testing.assert_array_equal(a.row_shares, b.row_shares)
    np.testing.assert_array_equal(a.q_col, b.q_col)
    assert not np.array_equal(a.row_shares, c.row_shares)
    np.testing.assert_array_equal(np.random.get_state()[1], state)


def _numpy_matching(game, p, seed, sd_r, sd_c, one):
    """The matching loop written with numpy, one call per step, as it was before it was
    compiled (issue 33): the specification the compiled loop must meet number for number,
    random stream included."""
    rng = mt.make_rng(seed)
    big = p.population
    q0 = max(game.row.max(), game.col.max()) if p.q_init is None else p.q_init

    def choose(q):
        n, k = q.shape
        is_max = q >= q.max(axis=1, keepdims=True)
        greedy = np.argmax(np.where(is_max, rng.random((n, k)), -1.0), axis=1)
        explore = rng.random(n) < p.beta
        return np.where(explore, rng.integers(k, size=n), greedy)

    def step(q, who, act, reward):
        q[who, act] = q[who, act] + p.rho * (reward - p.gamma * q[who, act])

    if one:
        k = game.shape[0]
        q = np.full((big, k), float(q0))
        shares = np.empty((p.rounds, k))
        for t in range(p.rounds):
            act = choose(q)
            perm = rng.permutation(big)
            a, b = perm[:big // 2], perm[big // 2:]
            r_a = game.row[act[a], act[b]] + sd_r[act[a], act[b]] * rng.standard_normal(big // 2)
            r_b = game.row[act[b], act[a]] + sd_r[act[b], act[a]] * rng.standard_normal(big // 2)
            step(q, a, act[a], r_a)
            step(q, b, act[b], r_b)
            shares[t] = np.bincount(act, minlength=k) / big
        return shares, shares, q, q
    (m, n), idx = game.shape, np.arange(big)
    q_r, q_c = np.full((big, m), float(q0)), np.full((big, n), float(q0))
    rows, cols = np.empty((p.rounds, m)), np.empty((p.rounds, n))
    for t in range(p.rounds):
        a_r, a_c = choose(q_r), choose(q_c)
        partner = rng.permutation(big)
        opp = a_c[partner]
        r_r = game.row[a_r, opp] + sd_r[a_r, opp] * rng.standard_normal(big)
        r_c = game.col[a_r, opp] + sd_c[a_r, opp] * rng.standard_normal(big)
        step(q_r, idx, a_r, r_r)
        step(q_c, partner, opp, r_c)
        rows[t], cols[t] = np.bincount(a_r, minlength=m) / big, np.bincount(a_c, minlength=n) / big
    return rows, cols, q_r, q_c


@pytest.mark.parametrize("game,one", [(MATCHING_PENNIES, False), (PD, True), (PD, False),
                                      (gm.MatrixGame([[1, 2, 0], [0, 1, 3]], [[2, 0, 1], [1, 3, 0]]), False),
                                      (gm.MatrixGame.symmetric([[0, -1, 1], [1, 0, -1], [-1, 1, 0]]), True)])
@pytest.mark.parametrize("p", [mt.MatchingParams(population=30, rounds=300),
                               mt.MatchingParams(population=8, rounds=200, rho=0.5, gamma=0.7,
                                                 beta=0.4, noise_sd=0.5, q_init=0.0),
                               mt.MatchingParams(population=2, rounds=50, rho=1.0, beta=1.0)])
def test_the_compiled_loop_is_the_numpy_loop_number_for_number(game, one, p):
    """Every share of every round and every final Q-value equal to the numpy loop's, with
    per-cell noise that differs between the roles."""
    sd_r, sd_c = np.full(game.shape, p.noise_sd), np.full(game.shape, p.noise_sd / 3)
    for seed in (0, 5):
        got = mt.run_matching(game, p, seed, (sd_r, sd_r.T if one else sd_c), "one" if one else "two")
        want = _numpy_matching(game, p, seed, sd_r, sd_c, one)
        for g, w in zip((got.row_shares, got.col_shares, got.q_row, got.q_col), want):
            np.testing.assert_array_equal(g, w)


def test_update_is_the_papers_rule():
    """Q(a) <- Q(a) + rho (R - gamma Q(a)): with a constant payoff R and no noise, after
    t updates Q = (R / gamma) (1 - (1 - rho gamma)^t)."""
    g = gm.MatrixGame([[2.0]], [[-1.0]])
    p = mt.MatchingParams(population=6, rounds=25, rho=0.2, gamma=0.5, beta=0.0, noise_sd=0.0,
                          q_init=0.0)
    r = mt.run_two_population(g, p, seed=0)
    t = p.rounds
    np.testing.assert_allclose(r.q_row, 2.0 / 0.5 * (1 - (1 - 0.2 * 0.5) ** t))
    np.testing.assert_allclose(r.q_col, -1.0 / 0.5 * (1 - (1 - 0.2 * 0.5) ** t))
    one = mt.run_one_population(gm.MatrixGame.symmetric([[2.0]]), p, seed=0)
    np.testing.assert_allclose(one.q_row, 2.0 / 0.5 * (1 - (1 - 0.2 * 0.5) ** t))


def test_exploration_rate_is_beta():
    """Greedy agents all prefer action 0; a share beta (k-1)/k plays something else."""
    g = gm.MatrixGame.symmetric([[1.0, 1.0], [0.0, 0.0]])
    p = mt.MatchingParams(population=200, rounds=400, beta=0.3, noise_sd=0.0, q_init=0.5)
    r = mt.run_one_population(g, p, seed=1)
    assert r.row_shares[100:, 1].mean() == pytest.approx(0.15, abs=0.01)


@pytest.mark.parametrize("seed", TEST_SEEDS)
def test_matching_pennies_population_time_average_is_half(seed):
    es = gm.equilibria(MATCHING_PENNIES)
    res = mt.run_matching(MATCHING_PENNIES, mt.MatchingParams(noise_sd=0.1), seed)
    assert res.mode == "two-population"
    comp = mt.compare(res, es)
    assert comp.distance < TOL_MATCHING_PENNIES
    # It hovers: the instantaneous shares swing widely around the equilibrium.
    assert comp.fluctuation > 0.1


@pytest.mark.parametrize("seed", TEST_SEEDS[:3])
def test_empirical_mixed_game_population_reaches_symmetric_equilibrium(empirical_mixed, seed):
    game, noise = empirical_mixed
    es = gm.equilibria(game)
    sym = gm.symmetric_equilibria(es)
    assert len(sym) == 1 and not sym[0].is_pure  # the game really has a mixed equilibrium
    res = mt.run_matching(game, mt.MatchingParams(), seed, noise)
    assert res.mode == "one-population"
    comp = mt.compare(res, es)
    assert comp.equilibrium is sym[0]  # one population: only symmetric ones compare
    assert comp.distance < TOL_EMPIRICAL_MIXED


def test_bias_shrinks_with_the_learning_rate(empirical_mixed):
    """Where the claim bends: greedy stateless learners keep stale, pessimistic Q-values
    for the method they stopped playing, which hurts the high-variance method
    (aggression: great against noise, terrible against itself).  The population settles
    below its equilibrium share, by less the smaller rho is."""
    game, noise = empirical_mixed
    es = gm.equilibria(game)
    eq = gm.symmetric_equilibria(es)[0]
    d = {}
    for rho in (0.1, 0.01):
        comp = mt.compare(mt.run_matching(game, mt.MatchingParams(rho=rho), 10, noise), es)
        d[rho] = comp.distance
        assert comp.row_average[1] < eq.row[1]  # aggression under-played
    assert d[0.1] > 1.5 * d[0.01]


def test_exploration_keeps_population_off_a_pure_equilibrium():
    """Prisoner's dilemma: the population defects (not the Pareto-better cooperation),
    but exploration keeps a share beta/2 cooperating: a floor the distance cannot beat."""
    es = gm.equilibria(PD)
    for beta in (0.02, 0.3):
        res = mt.run_matching(PD, mt.MatchingParams(rounds=2000, beta=beta), 0)
        comp = mt.compare(res, es)
        assert comp.floor == pytest.approx(beta / 2)
        assert comp.distance >= comp.floor - 0.02
        assert comp.distance == pytest.approx(beta / 2, abs=0.02)
        assert comp.row_average[1] > 0.8  # defect


def test_coordination_one_population_settles_on_a_pure_equilibrium():
    """The mixed equilibrium of a coordination game is unstable: from a uniform start the
    population tips to a pure one (here the Hicks-optimal one, which is also the better
    reply to a 50/50 population)."""
    es = gm.equilibria(COORDINATION)
    for seed in range(3):
        comp = mt.compare(mt.run_matching(COORDINATION, mt.MatchingParams(rounds=2000), seed), es)
        assert comp.equilibrium.is_pure and comp.equilibrium.row[0] == 1.0
        assert comp.distance <= comp.floor + 0.01


def test_stag_hunt_population_misses_the_hicks_optimal_equilibrium():
    """Stag hunt: (stag, stag) is Hicks-optimal, but hare is the better reply to a 50/50
    population (risk dominance), and the population ends at (hare, hare).  Convergence
    to *an* equilibrium does not make it the Hicks-optimal one."""
    es = gm.equilibria(STAG_HUNT)
    hicks = gm.hicks_optimal(es)
    for seed in range(3):
        comp = mt.compare(mt.run_matching(STAG_HUNT, mt.MatchingParams(rounds=2000), seed), es)
        assert comp.equilibrium.is_pure and comp.index not in hicks
        assert comp.row_average[1] > 0.95


def test_sweep_reports_growing_floor(empirical_mixed):
    game, noise = empirical_mixed
    es = gm.equilibria(game)
    rows = mt.exploration_sweep(game, es, mt.MatchingParams(rounds=1500), [0.02, 0.6], [0, 1],
                                noise)
    assert [r.beta for r in rows] == [0.02, 0.6]
    assert rows[1].floor == pytest.approx(0.2)  # repel's share >= 0.6 / 3
    assert rows[1].mean > rows[0].mean


def test_exploration_floor_formula():
    e = gm.Equilibrium(np.array([1.0, 0.0, 0.0]), np.array([0.2, 0.3, 0.5]), (0.0, 0.0))
    assert mt.exploration_floor(e, 0.3) == pytest.approx(0.2)  # 1 - (1 - 0.3 + 0.1)
    assert mt.exploration_floor(e, 0.0) == 0.0


def test_bad_parameters_and_designs():
    with pytest.raises(gm.GameError, match="symmetric"):
        mt.run_one_population(MATCHING_PENNIES, mt.MatchingParams(rounds=5))
    with pytest.raises(gm.GameError, match="even"):
        mt.run_one_population(PD, mt.MatchingParams(population=7, rounds=5))
    for bad in ({"rho": 0.0}, {"beta": 1.5}, {"population": 1}, {"rounds": 0},
                {"gamma": 0.0}, {"noise_sd": -1.0}, {"average_fraction": 0.0}):
        with pytest.raises(gm.GameError):
            replace(mt.MatchingParams(), **bad)
    with pytest.raises(gm.GameError, match="mode"):
        mt.run_matching(PD, mt.MatchingParams(rounds=5), mode="three")
