"""Matrix games with known answers, and the algebra of the paper's eqs. (4)-(8)."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from ei_sim.experiments.game import matrix as gm

PD = gm.MatrixGame([[3, 0], [5, 1]], [[3, 5], [0, 1]], ("cooperate", "defect"),
                   ("cooperate", "defect"))
MATCHING_PENNIES = gm.MatrixGame([[1, -1], [-1, 1]], [[-1, 1], [1, -1]])
COORDINATION = gm.MatrixGame.symmetric([[2, 0], [0, 1]])
# Row's strategy 1 strictly dominates; column best-responds with its strategy 2.
DOMINANT = gm.MatrixGame([[1, 4, 2], [3, 5, 4], [0, 1, 1]], [[2, 1, 3], [1, 0, 2], [3, 2, 0]])
HAWK_DOVE = gm.MatrixGame.symmetric([[0, 3], [1, 2]])


def _as_set(es):
    return sorted((tuple(np.round(e.row, 6)), tuple(np.round(e.col, 6))) for e in es)


@pytest.mark.parametrize("method", ["support", "vertex"])
def test_prisoners_dilemma_unique_pure_defect(method):
    es = gm.equilibria(PD, method)
    assert len(es) == 1
    e = es[0]
    assert e.is_pure
    np.testing.assert_allclose(e.row, [0, 1])
    np.testing.assert_allclose(e.col, [0, 1])
    assert e.payoffs == pytest.approx((1.0, 1.0))
    assert gm.hicks_optimal(es) == [0]
    # Mutual cooperation has the larger sum but is not an equilibrium: Hicks optimality
    # is among equilibria only, which is why the paper leaves efficiency a conjecture.
    assert not gm.is_equilibrium(PD, np.array([1.0, 0]), np.array([1.0, 0]))
    assert gm.dominant_strategies(PD) == (1, 1)


@pytest.mark.parametrize("method", ["support", "vertex"])
def test_matching_pennies_unique_mixed_half_half(method):
    es = gm.equilibria(MATCHING_PENNIES, method)
    assert len(es) == 1
    np.testing.assert_allclose(es[0].row, [0.5, 0.5], atol=1e-12)
    np.testing.assert_allclose(es[0].col, [0.5, 0.5], atol=1e-12)
    assert not es[0].is_pure
    assert es[0].payoffs == pytest.approx((0.0, 0.0), abs=1e-12)
    assert gm.pure_strategy_profiles(MATCHING_PENNIES) == []
    assert not es.degenerate


@pytest.mark.parametrize("method", ["support", "vertex"])
def test_coordination_two_pure_one_mixed(method):
    es = gm.equilibria(COORDINATION, method)
    assert len(es) == 3
    pure = [e for e in es if e.is_pure]
    mixed = [e for e in es if not e.is_pure]
    assert len(pure) == 2 and len(mixed) == 1
    np.testing.assert_allclose(mixed[0].row, [1 / 3, 2 / 3], atol=1e-9)
    np.testing.assert_allclose(mixed[0].col, [1 / 3, 2 / 3], atol=1e-9)
    assert mixed[0].payoffs == pytest.approx((2 / 3, 2 / 3))
    hicks = gm.hicks_optimal(es)
    assert len(hicks) == 1
    np.testing.assert_allclose(es[hicks[0]].row, [1, 0])
    assert es[hicks[0]].payoffs == pytest.approx((2.0, 2.0))
    assert sorted(gm.pure_strategy_profiles(COORDINATION)) == [(0, 0), (1, 1)]
    assert all(e.is_symmetric for e in es)


@pytest.mark.parametrize("method", ["support", "vertex"])
def test_dominant_strategy_game(method):
    row_dom, _ = gm.dominant_strategies(DOMINANT)
    assert row_dom == 1
    es = gm.equilibria(DOMINANT, method)
    assert len(es) == 1
    np.testing.assert_allclose(es[0].row, [0, 1, 0])
    np.testing.assert_allclose(es[0].col, [0, 0, 1])
    assert gm.pure_strategy_profiles(DOMINANT) == [(1, 2)]


@pytest.mark.parametrize("game", [PD, MATCHING_PENNIES, COORDINATION, DOMINANT, HAWK_DOVE])
def test_support_and_vertex_enumeration_agree(game):
    assert _as_set(gm.equilibria(game, "support")) == _as_set(gm.equilibria(game, "vertex"))


def test_every_reported_equilibrium_is_a_best_response_pair():
    rng = np.random.default_rng(np.random.SeedSequence(7))
    for _ in range(20):
        g = gm.MatrixGame(rng.normal(size=(3, 3)), rng.normal(size=(3, 3)))
        es = gm.equilibria(g)
        assert len(es) % 2 == 1  # generic games: odd number of equilibria
        for e in es:
            assert gm.is_equilibrium(g, e.row, e.col)
            assert e.row.sum() == pytest.approx(1) and e.col.sum() == pytest.approx(1)


def test_hawk_dove_symmetric_equilibrium_is_the_mixed_one():
    es = gm.equilibria(HAWK_DOVE)
    assert len(es) == 3
    sym = gm.symmetric_equilibria(es)
    assert len(sym) == 1
    np.testing.assert_allclose(sym[0].row, [0.5, 0.5])
    # The two asymmetric pure equilibria have the larger payoff sum (4 > 3).
    assert sorted(gm.hicks_optimal(es)) == [0, 1]


def test_degenerate_game_is_flagged():
    es = gm.equilibria(gm.MatrixGame.symmetric([[1, 1], [1, 1]]))
    assert es.degenerate
    assert any("degenerate" in n for n in es.notes)


def test_trivial_shapes():
    es = gm.equilibria(gm.MatrixGame([[5.0]], [[1.0]]), "vertex")
    assert len(es) == 1 and es[0].payoffs == (5.0, 1.0)
    es = gm.equilibria(gm.MatrixGame([[1, 2, 3]], [[0, 2, 1]]))
    assert len(es) == 1
    np.testing.assert_allclose(es[0].col, [0, 1, 0])


def test_nashpy_is_the_solver():
    """The enumeration is nashpy's (not a hand-written solver): same results."""
    import nashpy

    g = nashpy.Game(COORDINATION.row, COORDINATION.col)
    theirs = sorted((tuple(np.round(r, 6)), tuple(np.round(c, 6)))
                    for r, c in g.support_enumeration())
    assert theirs == _as_set(gm.equilibria(COORDINATION))


# ----------------------------------------------------------------- bad input


@pytest.mark.parametrize("row,col,msg", [
    ([[1, 2], [3]], [[1, 2], [3, 4]], "not rectangular"),
    ([[1, "x"], [3, 4]], [[1, 2], [3, 4]], "not a number"),
    ([[1, None], [3, 4]], [[1, 2], [3, 4]], "not a number"),
    ([[1, True], [3, 4]], [[1, 2], [3, 4]], "not a number"),
    ([[1, float("nan")], [3, 4]], [[1, 2], [3, 4]], "not finite"),
    ([[1, 2], [3, 4]], [[1, 2, 3], [3, 4, 5]], "same shape"),
    ([], [], "non-empty"),
    ([[]], [[]], "non-empty"),
    ([1, 2], [1, 2], "not a non-empty list"),
])
def test_bad_matrices_raise_game_error(row, col, msg):
    with pytest.raises(gm.GameError, match=msg):
        gm.MatrixGame(row, col)


def test_json_and_csv_loading(tmp_path):
    p = tmp_path / "g.json"
    p.write_text(json.dumps({"row": [[1, -1], [-1, 1]], "col": [[-1, 1], [1, -1]],
                             "labels": ["h", "t"]}))
    g = gm.load_game(p)
    assert g.row_labels == ("h", "t") and g.shape == (2, 2)
    np.testing.assert_array_equal(g.col, MATCHING_PENNIES.col)
    q = tmp_path / "sym.json"
    q.write_text(json.dumps({"row": [[2, 0], [0, 1]]}))
    assert gm.load_game(q).is_symmetric()
    c = tmp_path / "g.csv"
    c.write_text("# matching pennies\n1,-1\n-1,1\n\n-1,1\n1,-1\n")
    np.testing.assert_array_equal(gm.load_game(c).col, MATCHING_PENNIES.col)
    s = tmp_path / "s.csv"
    s.write_text("0,3\n1,2\n")
    assert gm.load_game(s).is_symmetric()


@pytest.mark.parametrize("text,msg", [
    ("1,2\n3,x\n", "line 2, column 2"),
    ("1,2\n3\n", "not rectangular"),
    ("1\n\n2\n\n3\n", "3 blocks"),
    ("", "empty"),
])
def test_bad_csv(tmp_path, text, msg):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(gm.GameError, match=msg):
        gm.load_game(p)


@pytest.mark.parametrize("text,msg", [
    ('{"col": [[1]]}', '"row"'),
    ('{"row": [[1, 2]], "col": [[1, 2]], "labels": ["a"]}', "labels"),
    ('{"row": [[1, 2]', "invalid JSON"),
    ('[1, 2]', "object"),
])
def test_bad_json(tmp_path, text, msg):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(gm.GameError, match=msg):
        gm.load_game(p)


def test_missing_file_is_game_error(tmp_path):
    with pytest.raises(gm.GameError, match="cannot read"):
        gm.load_game(tmp_path / "nope.json")


# ------------------------------------------------------- eqs. (3)-(8) of the paper


def _random_intervals(rng, n=1000):
    ia = rng.uniform(0.1, 30.0, n)
    ip = rng.uniform(0.1, 300.0, n)
    c = rng.uniform(0.0, 5.0, n)
    return ia, ip, c


def test_eq3_effectiveness_index():
    assert gm.effectiveness_index(2.0, 8.0, 1.0) == pytest.approx(0.3)


@pytest.mark.parametrize("rate", [1.0, 2.5, 10.0])
def test_eq5_to_7_linear_gain_payoff_is_T_rate_one_minus_ei(rate):
    """Eqs. (5)-(7): T [g I^p - g C] / (I^a + I^p) = T g (1 - EI) for gain(t) = g t
    when C is expressed in the gain's units (cost weight = g)."""
    rng = np.random.default_rng(np.random.SeedSequence(1))
    ia, ip, c = _random_intervals(rng)
    T = 1200.0
    pay = gm.individual_payoff(ia, ip, c, T, gm.linear_gain(rate), cost_weight=rate)
    np.testing.assert_allclose(pay, T * rate * (1 - gm.effectiveness_index(ia, ip, c)),
                               rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(gm.payoff_minus_scaled_one_minus_ei(ia, ip, c, T, rate, rate),
                               0.0, atol=1e-8)


def test_eq5_remainder_when_cost_is_not_in_gain_units():
    """With another cost weight the identity leaves T (g - w) C / (I^a + I^p): the
    proportionality of eq. (5) is exact only when cost and gain share units (or C = 0)."""
    rng = np.random.default_rng(np.random.SeedSequence(2))
    ia, ip, c = _random_intervals(rng)
    for rate, w in ((2.0, 1.0), (1.0, 3.0)):
        np.testing.assert_allclose(gm.payoff_minus_scaled_one_minus_ei(ia, ip, c, 600.0, rate, w),
                                   gm.ei_payoff_remainder(ia, ip, c, 600.0, rate, w), rtol=1e-10)
    zero = gm.payoff_minus_scaled_one_minus_ei(ia, ip, np.zeros_like(c), 600.0, 2.0, 1.0)
    np.testing.assert_allclose(zero, 0.0, atol=1e-8)


def test_eq8_payoff_order_is_minus_ei_order():
    """Eq. (8): payoff proportional to -EI up to a positive affine map, so the method
    ranking by payoff is the ranking by -EI."""
    rng = np.random.default_rng(np.random.SeedSequence(3))
    ia, ip, c = _random_intervals(rng, 50)
    pay = gm.individual_payoff(ia, ip, c, 1200.0, gm.linear_gain(1.5), 1.5)
    np.testing.assert_array_equal(np.argsort(pay, kind="stable"),
                                  np.argsort(-gm.effectiveness_index(ia, ip, c), kind="stable"))


def test_eq5_game_and_minus_ei_game_have_the_same_equilibria():
    """A positive affine map of each player's payoffs keeps the Nash equilibria, so the
    Table II game (eq. (5)) and the Table III game (-EI) have the same ones."""
    rng = np.random.default_rng(np.random.SeedSequence(4))
    for _ in range(10):
        ia = rng.uniform(0.5, 20, (3, 3))
        ip = rng.uniform(5, 100, (3, 3))
        c = rng.uniform(0, 3, (3, 3))
        ei = gm.effectiveness_index(ia, ip, c)
        pay = gm.individual_payoff(ia, ip, c, 1200.0, gm.linear_gain(2.0), 2.0)
        a = _as_set(gm.equilibria(gm.MatrixGame.symmetric(-ei)))
        b = _as_set(gm.equilibria(gm.MatrixGame.symmetric(pay)))
        assert a == b


def test_eq4_team_utility_and_conflict_count():
    gain = gm.linear_gain(2.0)
    assert gm.team_utility(10.0, 1.0, 20.0, 2.0, gain) == pytest.approx(20 + 40 - 3)
    assert gm.conflict_count(1200.0, 5.0, 15.0) == pytest.approx(60.0)


def test_table1_team_game_with_equal_cycles_is_the_ei_sum():
    """With every cycle of length L, K U = (T/L) g (2L - (I^a_1 + C_1) - (I^a_2 + C_2))
    = T g (2 - EI_1 - EI_2): the team optimum is the cell with the smallest EI sum, the
    quantity Hicks optimality of the -EI game maximises."""
    rng = np.random.default_rng(np.random.SeedSequence(5))
    L, T, g = 20.0, 1200.0, 1.0
    ia = rng.uniform(1, 8, (3, 3))
    c = rng.uniform(0, 2, (3, 3))
    ip = L - ia
    team = gm.team_payoff_game(ia, ip, c, T, gm.linear_gain(g), g)
    ei = gm.effectiveness_index(ia, ip, c)
    np.testing.assert_allclose(team.row, T * g * (2 - ei - ei.T))
    np.testing.assert_array_equal(team.row, team.col)
    best = gm.best_cells(team.row)
    assert best == gm.best_cells(-(ei + ei.T))


def test_linear_gain_rejects_non_positive():
    with pytest.raises(gm.GameError):
        gm.linear_gain(0.0)


def test_pure_modules_do_not_import_ros_or_matplotlib():
    """The pure core imports without rclpy (blocked) and does not pull in matplotlib."""
    import subprocess

    code = ("import sys; sys.modules['rclpy'] = None; "
            "import ei_sim.experiments.game.matrix, ei_sim.experiments.game.empirical, ei_sim.experiments.game.matching, "
            "ei_sim.cli.game; "
            "assert 'matplotlib' not in sys.modules, 'matplotlib imported'; "
            "assert not any(m.endswith('_msgs') for m in sys.modules)")
    subprocess.run([sys.executable, "-c", code], check=True)
