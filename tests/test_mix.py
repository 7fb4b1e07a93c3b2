"""The fixed-mix selector ``mix:METHOD=P,...``: each conflict draws its method with the
given probabilities; bad weights are one line and exit 2."""

import json
import subprocess
import sys
from collections import Counter

import numpy as np
import pytest

from ei_coordination.config import ConfigError, TrialConfig
from ei_coordination.selectors import registry
from ei_coordination.selectors.mix import MixSelector, parse_weights
from ei_msgs_py.records import Method


def test_draws_follow_the_weights():
    sel = registry.get("mix:repel=0.7,noise=0.2,aggression=0.1").factory(TrialConfig(), None)
    rng = np.random.default_rng(0)
    counts = Counter(sel.choose(lambda: float(rng.random()), 0, None) for _ in range(20000))
    assert counts[Method.REPEL] / 20000 == pytest.approx(0.7, abs=0.01)
    assert counts[Method.NOISE] / 20000 == pytest.approx(0.2, abs=0.01)
    assert counts[Method.AGGRESSION] / 20000 == pytest.approx(0.1, abs=0.01)


def test_a_draw_maps_to_its_cumulative_interval():
    sel = MixSelector(parse_weights("noise=0.25,repel=0.75"), "mix:noise=0.25,repel=0.75")
    assert [sel.choose(lambda u=u: u, 0, None) for u in (0.0, 0.2499, 0.25, 0.9999)] == [
        Method.NOISE, Method.NOISE, Method.REPEL, Method.REPEL]


def test_a_weight_of_one_is_that_fixed_method_conflict_for_conflict():
    from dataclasses import replace

    from ei_sim.world.runner import run_trial

    cfg = replace(TrialConfig(), robots=15, duration_s=200.0)
    fixed = run_trial(replace(cfg, selector="repel"), 3)
    mixed = run_trial(replace(cfg, selector="mix:repel=1"), 3)
    # the mix reads one number a conflict from the robot's stream, so the runs part ways
    # after the first conflict; every event still uses Repel
    assert mixed.summary.method_uses == {"noise": 0, "aggression": 0, "repel": mixed.summary.conflicts}
    assert fixed.summary.method_uses["repel"] == fixed.summary.conflicts > 0


@pytest.mark.parametrize("name, words", [
    ("mix:repel=0.9,noise=0.2", "sum to 1"),
    ("mix:repel=1.5,noise=-0.5", "number >= 0"),
    ("mix:walk=1", "unknown coordination method 'walk'"),
    ("mix:repel=nan", "number >= 0"),
    ("mix:repel=0.5,repel=0.5", "named twice"),
    ("mix:repel", "is not METHOD=P"),
    ("mix:", "METHOD=P"),
])
def test_bad_weights_are_one_line_and_exit_2(name, words):
    with pytest.raises(ConfigError, match=words.replace("(", r"\(")):
        TrialConfig(selector=name).validate()
    r = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "sim", "--selector", name,
                        "--duration", "5"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0]


def test_a_mix_runs_in_a_sweep_and_its_rows_name_it(tmp_path):
    spec = tmp_path / "mix.toml"
    spec.write_text('robots = [5]\nselectors = ["mix:repel=0.5,noise=0.5"]\ncosts = ["none"]\n'
                    'trials = 2\nduration_s = 30\ncheckpoints_s = [30]\n')
    r = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "sweep", str(spec), "--out",
                        str(tmp_path / "out"), "--workers", "1", "--no-progress"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    import csv

    rows = list(csv.DictReader((tmp_path / "out" / "results.csv").open()))
    assert len(rows) == 2 and {row["selector"] for row in rows} == {"mix:repel=0.5,noise=0.5"}
    assert json.loads((tmp_path / "out" / "sweep.json").read_text())["planned_trials"] == 2
