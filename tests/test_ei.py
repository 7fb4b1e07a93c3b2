"""EI arithmetic (paper eqs. 1-3) on hand-computed timelines; the Q update; epsilon-greedy."""

import numpy as np
import pytest

from ei_coordination.ei import Timeline, active_coordination_cost, effectiveness_index
from ei_coordination.learning import StatelessQ
from ei_coordination.selectors.ei_learner import EISelector
from ei_coordination.selectors.rnd import RandomSelector
from ei_msgs_py.records import Method

DT = 0.1


def test_ei_formula():
    assert active_coordination_cost(2.0, 0.5) == 2.5
    assert effectiveness_index(2.0, 8.0, 0.5) == pytest.approx(0.25)
    assert effectiveness_index(2.0, 8.0, 0.0) == pytest.approx(0.2)  # C = 0
    assert effectiveness_index(2.0, 0.0, 1.0) == pytest.approx(1.5)  # zero-length passive
    with pytest.raises(ValueError):
        effectiveness_index(0.0, 0.0, 0.0)


def test_timeline_closes_event_j_at_conflict_j_plus_1():
    tl = Timeline(robot=4, dt=DT, fuel_weight=0.5)
    assert tl.start(100, other=7, fuel=90.0, method=Method.REPEL) is None
    tl.end_active(120, fuel=86.0)  # 2 s active, 4 units of fuel
    ev = tl.start(200, other=2, fuel=85.0)  # passive 8 s
    assert (ev.robot, ev.method, ev.other) == (4, Method.REPEL, 7)
    assert ev.i_active == pytest.approx(2.0) and ev.i_passive == pytest.approx(8.0)
    assert ev.fuel == pytest.approx(4.0) and ev.c == pytest.approx(2.0)
    assert ev.ei == pytest.approx((2.0 + 2.0) / 10.0) and ev.reward == -ev.ei


def test_zero_passive_interval():
    tl = Timeline(0, DT, 0.0)
    tl.start(10, 1, 50.0)
    tl.end_active(15, 50.0)
    ev = tl.start(15, 1, 50.0)
    assert ev.i_passive == 0.0 and ev.ei == pytest.approx(1.0)


def test_last_event_closed_at_trial_end_even_if_still_active():
    tl = Timeline(0, DT, 1.0)
    tl.start(10, 1, 50.0)
    tl.end_active(30, 49.0)
    ev = tl.finish(110, 40.0)
    assert ev.i_active == pytest.approx(2.0) and ev.i_passive == pytest.approx(8.0)
    assert ev.ei == pytest.approx((2.0 + 1.0) / 10.0)
    tl.start(120, 1, 40.0)  # still active when the trial ends: passive = 0
    ev = tl.finish(125, 39.5)
    assert ev.i_active == pytest.approx(0.5) and ev.i_passive == 0.0
    assert ev.ei == pytest.approx((0.5 + 0.5) / 0.5)
    assert tl.finish(130, 39.0) is None


def test_q_update_exactly_as_the_paper():
    q = StatelessQ(3, rho=0.5, gamma=1.0, beta=0.0, q_init=0.0)
    q.update(1, -0.4)
    assert q.q.tolist() == [0.0, -0.2, 0.0]
    q.update(1, -0.4)
    assert q.q[1] == pytest.approx(-0.2 + 0.5 * (-0.4 + 0.2))


def test_q_update_with_gamma_not_one():
    q = StatelessQ(3, rho=0.5, gamma=0.5, beta=0.0, q_init=-1.0)
    q.update(0, -0.2)  # -1 + 0.5 * (-0.2 - 0.5 * -1) = -0.85
    assert q.q[0] == pytest.approx(-0.85)
    for _ in range(200):  # fixed point: Q = R / gamma
        q.update(0, -0.2)
    assert q.q[0] == pytest.approx(-0.4)


def test_epsilon_greedy_frequencies():
    rng = np.random.default_rng(12345)
    beta, n = 0.3, 60000
    q = StatelessQ(3, rho=0.5, gamma=1.0, beta=beta)
    q.q[:] = [-0.5, -0.1, -0.9]  # method 1 is greedy
    counts = np.bincount([q.choose(rng.random(), rng.random()) for _ in range(n)], minlength=3) / n
    expected = np.array([beta / 3, 1 - beta + beta / 3, beta / 3])
    assert np.allclose(counts, expected, atol=0.01)


def test_ties_are_broken_uniformly():
    rng = np.random.default_rng(7)
    q = StatelessQ(3, rho=0.5, gamma=1.0, beta=0.0)
    counts = np.bincount([q.choose(rng.random(), rng.random()) for _ in range(30000)], minlength=3)
    assert np.allclose(counts / counts.sum(), 1 / 3, atol=0.015)


def test_ei_selector_learns_from_closed_events():
    sel = EISelector("ei", rho=1.0, gamma=1.0, beta=0.0, q_init=0.0)
    tl = Timeline(0, DT, 0.0)
    tl.start(0, 1, 10.0, method=Method.NOISE)
    tl.end_active(50, 10.0)
    ev = tl.start(100, 1, 10.0)  # EI 0.5
    sel.observe(ev)
    assert ev.q == {"noise": -0.5, "aggression": 0.0, "repel": 0.0}
    assert sel.choose(lambda: 0.0, 100, tl) in (Method.AGGRESSION, Method.REPEL)


def test_random_selector_is_uniform():
    rng = np.random.default_rng(1)
    sel = RandomSelector()
    counts = np.bincount([int(sel.choose(rng.random, 0, None)) for _ in range(30000)], minlength=3)
    assert np.allclose(counts / counts.sum(), 1 / 3, atol=0.015)


def test_a_decaying_exploration_rate_halves_every_beta_decay_s():
    """``learning.beta_decay_s`` (docs/where_ei_works.md, factor 14): beta(t) = beta x
    2^(-t / beta_decay_s); 0 keeps beta constant.  With Q favouring Repel, a draw u_explore
    = 0.07 explores while beta(t) > 0.07 and not after (beta 0.1: until t = 0.515 halvings)."""
    from ei_coordination.config import from_mapping
    from ei_coordination.selectors import make_selector

    cfg = from_mapping({"selector": "ei", "learning": {"beta": 0.1, "beta_decay_s": 60.0}})
    sel = make_selector(cfg, None)
    sel.learner.q[:] = [-1.0, -1.0, 0.0]
    draws = iter([0.07, 0.0] * 3)  # explore draw 0.07; the pick 0.0 is Noise when exploring
    picks = [sel.choose(lambda: next(draws), t, None) for t in (300, 320, 600)]  # 30, 32, 60 s
    assert picks == [Method.NOISE, Method.REPEL, Method.REPEL]  # beta 0.0707, 0.0691, 0.05
    assert sel.learner.beta == pytest.approx(0.05)  # one halving at 60 s
    const = make_selector(from_mapping({"selector": "ei"}), None)
    const.choose(lambda: 0.5, 10_000, None)
    assert const.learner.beta == 0.1
