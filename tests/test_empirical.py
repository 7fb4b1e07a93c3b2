"""Events -> paired conflicts -> per-cell statistics -> games, and Assumption 1 drift."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from ei_sim.experiments.game import empirical as emp
from ei_sim.experiments.game import matrix as gm
from ei_msgs_py.records import Method

SPEC_LINE = {"robot": 3, "index": 7, "method": "noise", "other": 5, "start_tick": 1234,
             "active_end_tick": 1250, "next_start_tick": 1400, "start_s": 123.4,
             "i_active": 1.6, "i_passive": 15.0, "fuel": 0.8, "c": 0.8, "ei": 0.144,
             "reward": -0.144, "q": {"noise": -0.1, "aggression": -0.2, "repel": -0.15},
             "selector": "ei"}


def ev(robot, other, start, method="noise", active=10, passive=90, c=0.0, index=0):
    """One event line; EI consistent with eq. (3) at dt = 0.1."""
    ia, ip = active * 0.1, passive * 0.1
    ei = (ia + c) / (ia + ip)
    return {"robot": robot, "index": index, "method": method, "other": other,
            "start_tick": start, "active_end_tick": start + active,
            "next_start_tick": start + active + passive, "c": c, "fuel": c, "ei": ei,
            "reward": -ei, "q": {}, "selector": "ei"}


def trial(lines, **kw):
    return emp.parse_events([json.dumps(x) for x in lines], "test", **kw)


def test_spec_line_parses():
    t = trial([SPEC_LINE])
    e = t.events[0]
    assert e.method is Method.NOISE and e.other == 5
    assert e.i_active == pytest.approx(1.6) and e.i_passive == pytest.approx(15.0)
    assert t.group_size == 2  # robots 3 and 5


def test_pairing_rules():
    lines = [
        ev(0, 1, 100), ev(1, 0, 103),  # pair (3 ticks apart)
        ev(0, 1, 500), ev(1, 0, 506),  # 6 ticks apart: not a pair at tolerance 5
        ev(2, 3, 900), ev(3, 4, 900),  # 2 names 3 but 3 names 4: not a pair
        ev(4, -1, 900),  # unknown other
        ev(5, 6, 1000), ev(6, 5, 1001), ev(6, 5, 1004),  # one of 5's events, two of 6's
    ]
    t = trial(lines)
    pairs = emp.pair_events(t.events, tol_ticks=5)
    got = sorted((p.a.robot, p.a.start_tick, p.b.robot, p.b.start_tick) for p in pairs)
    assert got == [(0, 100, 1, 103), (5, 1000, 6, 1001)]
    used = [id(e) for p in pairs for e in (p.a, p.b)]
    assert len(used) == len(set(used))  # each event in at most one pair
    assert len(emp.pair_events(t.events, tol_ticks=6)) == 3


def test_bad_lines_are_clear_errors():
    with pytest.raises(emp.EmpiricalError, match=r"test:2: not valid JSON"):
        emp.parse_events([json.dumps(SPEC_LINE), "{not json"], "test")
    bad = dict(SPEC_LINE)
    del bad["start_tick"]
    with pytest.raises(emp.EmpiricalError, match=r"test:1: missing field 'start_tick'"):
        emp.parse_events([json.dumps(bad)], "test")
    with pytest.raises(emp.EmpiricalError, match="unknown coordination method"):
        emp.parse_events([json.dumps(dict(SPEC_LINE, method="teleport"))], "test")
    with pytest.raises(emp.EmpiricalError, match="bad field value"):
        emp.parse_events([json.dumps(dict(SPEC_LINE, robot=None))], "test")
    with pytest.raises(emp.EmpiricalError, match="JSON object"):
        emp.parse_events(["[1, 2]"], "test")


def test_undefined_ei_events_are_dropped_and_counted():
    t = trial([SPEC_LINE, dict(SPEC_LINE, ei=float("nan")),
               dict(SPEC_LINE, next_start_tick=1200)])
    assert len(t.events) == 1 and t.n_invalid == 2 and t.n_lines == 3


def test_no_paired_conflicts_is_an_error(tmp_path):
    p = emp.write_events(tmp_path / "e.jsonl", [ev(0, -1, 100), ev(1, 2, 100)])
    with pytest.raises(emp.EmpiricalError, match="no paired conflicts"):
        emp.build_empirical([emp.load_events(p)])
    empty = tmp_path / "empty.jsonl"
    empty.write_text("")
    with pytest.raises(emp.EmpiricalError, match="no paired conflicts"):
        emp.build_empirical([emp.load_events(empty)])
    with pytest.raises(emp.EmpiricalError, match="cannot read"):
        emp.load_events(tmp_path / "missing.jsonl")


def test_cells_are_per_side_and_symmetrised():
    lines = [ev(0, 1, 100, "noise", active=10), ev(1, 0, 100, "repel", active=30),
             ev(0, 1, 300, "noise", active=20), ev(1, 0, 301, "noise", active=40),
             ev(0, 1, 500, "repel", active=30), ev(1, 0, 500, "repel", active=30)]
    eg = emp.build_empirical([trial(lines)])
    assert eg.labels == ("noise", "repel")
    np.testing.assert_array_equal(eg.counts(), [[2, 1], [1, 2]])
    ia = eg.mean_matrix("i_active")
    np.testing.assert_allclose(ia, [[3.0, 1.0], [3.0, 3.0]])
    g = eg.ei_game()
    assert g.is_symmetric()
    np.testing.assert_allclose(g.row, -eg.mean_matrix("ei"))
    # diagonal cell: two sides of one conflict are one unit for the interval
    assert eg.cells[(Method.NOISE, Method.NOISE)].estimate("ei").n == 1
    assert eg.ei_record_discrepancy() < 1e-12


def test_estimate_is_a_t_interval_over_clusters():
    rng = np.random.default_rng(np.random.SeedSequence(0))
    x = rng.normal(3.0, 1.0, 40)
    e = emp.estimate(x)
    lo, hi = stats.t.interval(0.95, 39, loc=x.mean(), scale=stats.sem(x))
    assert (e.lo, e.hi) == (pytest.approx(lo), pytest.approx(hi))
    pairs = np.repeat(np.arange(20), 2)
    assert emp.estimate(x, pairs).n == 20
    assert emp.estimate(x[:1]).n == 1 and np.isnan(emp.estimate(x[:1]).lo)


@pytest.fixture(scope="module")
def synthetic():
    lines = emp.synthetic_events(emp.EXAMPLE_MIXED_EI_TABLE, n_robots=12, n_rounds=300, seed=1)
    return emp.build_empirical([trial(lines)])


def test_synthetic_trial_recovers_its_ei_table(synthetic):
    eg = synthetic
    assert eg.pairing.n_pairs == 12 // 2 * 300 and eg.pairing.n_unpaired == 0
    assert eg.labels == ("noise", "aggression", "repel")
    c = eg.counts()
    np.testing.assert_array_equal(c, c.T)
    # log-normal noise (sd 0.1) and tick rounding: means within 2% of the table
    np.testing.assert_allclose(eg.mean_matrix("ei"), emp.EXAMPLE_MIXED_EI_TABLE, rtol=0.02)
    for cell in eg.cell_rows():
        e = cell.estimate("ei")
        assert e.lo < e.mean < e.hi
    es = gm.equilibria(eg.ei_game())
    sym = gm.symmetric_equilibria(es)
    assert len(sym) == 1
    np.testing.assert_allclose(sym[0].row, [0.7, 0.3, 0.0], atol=0.02)


def test_eq5_to_8_on_empirical_data(synthetic):
    """Eq. (5) payoffs per event, averaged per cell, equal T g (1 - EI) when the cost
    weight is the gain rate, and give the same equilibria as the -EI game."""
    T, g = 1200.0, 2.0
    pay = synthetic.payoff_game(T, g, g)
    ref = synthetic.one_minus_ei_game(T, g)
    np.testing.assert_allclose(pay.row, ref.row, rtol=1e-12)
    a = gm.equilibria(pay)
    b = gm.equilibria(synthetic.ei_game())
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x.row, y.row, atol=1e-9)


def test_team_game_optimum_matches_ei_sum_when_cycles_are_equal(synthetic):
    """The synthetic trial has a constant conflict cycle, so Table I's K U is T g (2 -
    EI_1 - EI_2) with C = 0: its optimum is the cell of smallest EI sum."""
    team = synthetic.team_game(1200.0, 1.0, 1.0)
    ei = synthetic.mean_matrix("ei")
    best = gm.best_cells(team.row, tol=1e-3)
    assert set(best) == set(gm.best_cells(-(ei + ei.T), tol=1e-3))


def test_methods_without_complete_cells_are_dropped():
    # aggression only ever meets noise: cells (aggression, aggression) and
    # (aggression, repel) are empty, so aggression cannot be in the game.
    lines = [ev(0, 1, 100, "noise"), ev(1, 0, 100, "noise"),
             ev(0, 1, 300, "repel"), ev(1, 0, 300, "repel"),
             ev(0, 1, 500, "noise"), ev(1, 0, 500, "repel"),
             ev(0, 1, 700, "aggression"), ev(1, 0, 700, "noise")]
    eg = emp.build_empirical([trial(lines)])
    assert eg.labels == ("noise", "repel")
    assert eg.dropped == (Method.AGGRESSION,)
    with pytest.raises(emp.EmpiricalError, match="no complete set"):
        emp.build_empirical([trial([ev(0, 1, 100, "noise"), ev(1, 0, 100, "repel")])])


def test_single_method_trial_gives_a_1x1_game():
    eg = emp.build_empirical([trial([ev(0, 1, 100, "repel"), ev(1, 0, 100, "repel")])])
    assert eg.ei_game().shape == (1, 1)


def test_halves_drift_detects_a_drifting_trial():
    table = 0.5 * emp.EXAMPLE_MIXED_EI_TABLE  # room for active intervals to grow by 50%
    still = trial(emp.synthetic_events(table, n_rounds=600, seed=2))
    moving = trial(emp.synthetic_events(table, n_rounds=600, seed=2, drift=0.5))
    rows_still = {(d.method, d.quantity): d for d in emp.halves_drift(still)}
    rows_moving = {(d.method, d.quantity): d for d in emp.halves_drift(moving)}
    for m in Method:
        s = rows_still[(m, "i_active")]
        assert abs(s.relative) < 0.1 and s.p_value > 1e-3
        d = rows_moving[(m, "i_active")]
        assert d.relative > 0.1 and d.p_value < 0.01 and d.diff_lo > 0
        assert rows_moving[(m, "i_passive")].diff < 0  # the cycle length is fixed
    with pytest.raises(emp.EmpiricalError):
        emp.halves_drift(still, split=1.0)


def test_group_size_drift_across_files():
    small = trial(emp.synthetic_events(emp.EXAMPLE_MIXED_EI_TABLE, n_robots=4, seed=3))
    crowded = trial(emp.synthetic_events(emp.EXAMPLE_MIXED_EI_TABLE * 1.5, n_robots=10,
                                         seed=4))
    assert (small.group_size, crowded.group_size) == (4, 10)
    rows = emp.group_size_drift([crowded, small])
    ei = {d.method: d for d in rows if d.quantity == "ei"}
    for m in Method:
        assert ei[m].group_sizes == (4, 10)
        assert ei[m].estimates[1].mean > ei[m].estimates[0].mean
        assert ei[m].relative_range > 0.3
    given = trial(emp.synthetic_events(emp.EXAMPLE_MIXED_EI_TABLE, n_robots=4, seed=3),
                  group_size=39)
    assert given.group_size == 39


def test_unknown_other_fraction_leaves_events_unpaired():
    lines = emp.synthetic_events(emp.EXAMPLE_MIXED_EI_TABLE, n_robots=6, n_rounds=100, seed=5,
                                 unknown_other=0.3)
    eg = emp.build_empirical([trial(lines)])
    assert eg.pairing.n_unpaired > 0
    assert eg.pairing.n_valid == eg.pairing.n_unpaired + 2 * eg.pairing.n_pairs
