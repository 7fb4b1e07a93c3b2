"""Checkpoints (issue 24, item 5): a trial reports the configured checkpoints within it
and always its last moment; nothing past its end."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

from support.bagmaker import make_bag, small_config
from ei_coordination.config import TrialConfig

from ei_sim.world.runner import run_trial
from ei_sim.world.summary import reported_checkpoints

CLI = [sys.executable, "-m", "ei_sim.cli.main"]


def test_reported_checkpoints():
    cfg = TrialConfig(duration_s=60.0)  # the paper's checkpoints, 600 and 1200 s
    assert reported_checkpoints(cfg) == {"60": 600}
    cfg = TrialConfig(duration_s=1200.0)
    assert reported_checkpoints(cfg) == {"600": 6000, "1200": 12000}
    cfg = TrialConfig(duration_s=90.0, checkpoints_s=(30.0, 600.0))
    assert reported_checkpoints(cfg) == {"30": 300, "90": 900}


def test_sim_reports_only_checkpoints_within_the_trial_and_its_end():
    r = subprocess.run(CLI + ["sim", "--robots", "3", "--duration", "60", "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["delivered_at"] == {"60": s["pucks_delivered"]}


def test_the_last_moment_counts_every_delivery():
    cfg = replace(TrialConfig(robots=3, duration_s=45.0, checkpoints_s=(20.0,)), selector="repel")
    s = run_trial(cfg, 2).summary
    assert list(s.delivered_at) == ["20", "45"]
    assert s.delivered_at["45"] == s.pucks_delivered >= s.delivered_at["20"]


def test_report_of_a_short_bag_gives_its_end_not_question_marks(tmp_path):
    cfg = replace(small_config(robots=3, duration_s=20.0), checkpoints_s=(600.0, 1200.0))
    bag = tmp_path / "short.mcap"
    made = make_bag(bag, cfg, seed=3)
    r = subprocess.run(CLI + ["report", str(bag), "--no-plots"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert "?" not in r.stdout and f"(20 s: {made['pucks_delivered']})" in r.stdout, r.stdout
    assert "summary check: the fields recomputed from the bag equal" in r.stderr


def test_an_unknown_set_key_lists_the_valid_ones():
    r = subprocess.run(CLI + ["sim", "--set", "world.arena=3", "--duration", "1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1, r.stderr
    assert "did you mean 'arena_size'?" in r.stderr and "(valid: arena_size, dt," in r.stderr
    r = subprocess.run(CLI + ["sim", "--set", "robts=3", "--duration", "1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "did you mean 'robots'?" in r.stderr and "world" in r.stderr
