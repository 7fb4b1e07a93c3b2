"""The Python API (issue 24, item 13): ``ei_foraging.run_trial(config, seed)`` is
``ei-forage sim`` from Python, with a time series of deliveries and method shares."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import ei_foraging

CLI = [sys.executable, "-m", "ei_sim.cli.main"]


@pytest.fixture(scope="module")
def trial():
    return ei_foraging.run_trial({"robots": 8, "selector": "ei", "duration_s": 60.0}, seed=3)


def test_the_summary_is_sims(trial):
    r = subprocess.run(CLI + ["sim", "--robots", "8", "--selector", "ei", "--duration", "60",
                              "--seed", "3", "--json"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == trial.summary.to_dict()
    assert set(trial.summary.to_dict()) == set(ei_foraging.summary_fields())


def test_the_series_agrees_with_the_summary(trial):
    s = trial.series
    assert s.tick[0] == 0 and s.tick[-1] == trial.config.ticks and np.all(np.diff(s.tick) > 0)
    assert np.allclose(s.time_s, s.tick * trial.config.world.dt)
    assert s.delivered[0] == 0 and s.delivered[-1] == trial.summary.pucks_delivered
    assert np.all(np.diff(s.delivered) >= 0)
    total = sum(s.shares.values())
    assert np.allclose(total, 1.0)
    assert set(s.shares) == {"foraging", "dead", "noise", "aggression", "repel"}
    assert max(s.shares["noise"].max(), s.shares["aggression"].max(), s.shares["repel"].max()) > 0
    rows = s.rows()
    assert len(rows) == s.tick.size and rows[-1]["delivered"] == trial.summary.pucks_delivered
    assert json.loads(json.dumps(trial.to_dict()))["summary"] == trial.summary.to_dict()


def test_configs_in_every_form():
    a = ei_foraging.run_trial(ei_foraging.config(robots=3, duration_s=20.0), seed=1, every=50)
    b = ei_foraging.run_trial({"robots": 3, "duration_s": 20.0}, 1, every=50)
    assert a.summary == b.summary and list(a.series.tick) == [0, 50, 100, 150, 200]
    with pytest.raises(ei_foraging.ConfigError, match="robots"):
        ei_foraging.run_trial({"robots": 0})
    with pytest.raises(ei_foraging.ConfigError):
        ei_foraging.run_trial({"robots": 3}, every=0)
