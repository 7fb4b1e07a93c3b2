"""Intervals of non-negative quantities stay non-negative, and `game` warns when its
equilibria rest on few paired conflicts (issue 24, items 2 and 8)."""

from __future__ import annotations

import json

import numpy as np

from ei_sim.experiments.game import empirical as emp
from ei_coordination.intervals import mean_interval
from ei_sim.cli import game as game_cli

FAST = ["--rounds", "300", "--population", "20", "--sweep-betas", "0.02", "--sweep-seeds", "1"]


def test_a_t_interval_that_stays_positive_is_kept():
    lo, hi, method = mean_interval([30.0, 33, 31, 34, 32])
    assert method == "t" and 0 < lo < 32 < hi


def test_a_skewed_non_negative_sample_gets_a_non_negative_interval():
    v = [0.0, 0.0, 0.1, 0.0, 7.0, 0.2]
    from scipy import stats

    t_lo = np.mean(v) - stats.t.ppf(0.975, 5) * np.std(v, ddof=1) / np.sqrt(6)
    assert t_lo < 0  # what Student t gives
    lo, hi, method = mean_interval(v)
    assert method == "bootstrap" and 0 <= lo <= np.mean(v) <= hi
    assert mean_interval(v) == (lo, hi, method)  # reproducible


def test_a_sample_with_negative_values_keeps_its_t_interval():
    assert mean_interval([-1.0, 0.5, 2.0])[2] == "t"


def test_game_estimates_of_times_never_reach_below_zero():
    e = emp.estimate(np.array([0.0, 0.0, 0.1, 0.0, 7.0]))
    assert e.lo >= 0 and e.lo <= e.mean <= e.hi


def test_game_warns_when_cells_rest_on_few_conflicts(tmp_path, capsys):
    few = emp.write_events(tmp_path / "few.jsonl", emp.synthetic_events(
        emp.EXAMPLE_MIXED_EI_TABLE, n_robots=4, n_rounds=12, seed=3))
    rc = game_cli.main([str(few), "--json", *FAST])
    out, err = capsys.readouterr()
    assert rc == 0, err
    warn = [ln for ln in err.splitlines() if ln.startswith("ei-forage game: warning:")]
    assert len(warn) == 1 and "paired conflicts of" in warn[0] and "fewer than 10" in warn[0], err
    report = json.loads(out)
    for cell in report["cells"]:
        for q in emp.QUANTITIES:
            lo = cell[q]["ci"][0]
            assert lo is None or lo >= 0 or cell[q]["mean"] < 0, (cell, q)


def test_game_is_quiet_on_plenty_of_conflicts(tmp_path, capsys):
    many = emp.write_events(tmp_path / "many.jsonl", emp.synthetic_events(
        emp.EXAMPLE_MIXED_EI_TABLE, n_robots=10, n_rounds=150, seed=1))
    rc = game_cli.main([str(many), "--json", *FAST])
    err = capsys.readouterr().err
    assert rc == 0 and "warning" not in err, err
