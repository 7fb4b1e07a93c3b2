"""Named worlds: ``--world teambots`` (the default) and ``--world solver``, the
project's first world, which must print exactly what it printed before the TeamBots
world existed.  The expected outputs below were produced by the code of the last
commit before the change (6543e6a) and are kept as they came."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from ei_coordination.config import WORLDS, ConfigError, TrialConfig, world_config
from ei_sim.world.runner import run_trial

DATA = Path(__file__).parent / "data"

# (selector, cost, robots) -> (pucks, conflicts, events digest) of a 300 s trial, seed 3,
# printed by `ei-forage sim` at commit 6543e6a
BEFORE = {
    ("acim", "unknown", 5): (40, 113, "b6f48a10903f789f77133fa8e715438b748ec777b6e7871d5406e998dd2cae0d"),
    ("rnd", "known", 39): (37, 612, "dba47cca70db2ab0748af518bcaaf44d7852ae1d41a2ac64628def826919c169"),
}


def cli(*args):
    return subprocess.run([sys.executable, "-m", "ei_sim.cli.main", *args], capture_output=True,
                          text=True, timeout=300)


def test_the_issue_command_prints_exactly_what_it_printed_before():
    r = cli("sim", "--robots", "5", "--selector", "ei", "--duration", "120", "--seed", "0",
            "--world", "solver", "--json")
    assert r.returncode == 0, r.stderr
    # every field it printed keeps its value; the regime's fields came later, and the
    # checkpoints past the trial's end, null then, gave way to its last moment (120 s)
    before = json.loads((DATA / "solver_issue_ei_5_120_seed0.json").read_text())
    now = json.loads(r.stdout)
    assert before.pop("delivered_at") == {"1200": None, "600": None}
    assert now.pop("delivered_at") == {"120": before["pucks_delivered"]}
    assert {k: now[k] for k in before} == before
    assert set(now) - set(before) == {"coordination_share", "reconflict_share", "timeout_share",
                                      "decisions_per_robot_min", "longest_event_s", "long_event_share"}


@pytest.mark.parametrize("key", sorted(BEFORE))
def test_solver_world_trials_are_bit_for_bit_the_old_ones(key):
    selector, cost, robots = key
    base = world_config("solver")
    cfg = replace(base, robots=robots, selector=selector, duration_s=300.0,
                  cost=replace(base.cost, scenario=cost))
    s = run_trial(cfg, 3).summary  # ACIM: the thresholds shipped for the solver world
    assert (s.pucks_delivered, s.conflicts, s.events_digest) == BEFORE[key]


def test_teambots_is_the_default_and_differs_from_solver():
    assert world_config("teambots") == TrialConfig()
    tb, sv = world_config("teambots"), world_config("solver")
    assert tb.world.model == "teambots" and sv.world.model == "solver"
    assert tb.world.max_speed == pytest.approx(0.4 * 0.508) and sv.world.max_speed == 0.508
    assert (tb.world.puck_radius, tb.world.puck_speed, tb.world.home_radius) == (0.0762, 0.61, 0.4)


def test_a_config_still_overrides_a_named_world():
    r = cli("sim", "--world", "solver", "--robots", "3", "--duration", "5", "--json",
            "--set", "world.max_speed=0.3", "--selector", "noise")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["robots"] == 3


def test_an_unknown_world_is_one_line_and_exit_2():
    r = cli("sim", "--world", "stage", "--duration", "5")
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "unknown world 'stage'" in lines[0]
    assert all(name in lines[0] for name in WORLDS)
    with pytest.raises(ConfigError):
        world_config("stage")


def test_a_sweep_spec_names_its_world(tmp_path):
    from ei_sim.experiments.spec import SpecError, parse_spec

    text = 'robots = [3]\nselectors = ["noise"]\ncosts = ["none"]\ntrials = 1\nduration_s = 10\n'
    assert parse_spec(text + 'world = "solver"\n').base.world.model == "solver"
    assert parse_spec(text).base.world.model == "teambots"
    with pytest.raises(SpecError, match="unknown world"):
        parse_spec(text + 'world = "stage"\n')


def test_no_module_of_the_robot_names_a_world():
    """What differs between worlds reaches the robot as parameters (its body, the named
    world's config values): no module of the robot package says ``teambots``."""
    import ei_coordination

    root = Path(ei_coordination.__file__).parent
    naming = [str(p.relative_to(root)) for p in sorted(root.rglob("*.py"))
              if "teambots" in p.read_text().lower()]
    assert naming == []


def test_one_table_of_world_models():
    from ei_msgs_py.worlds import ACIM_THRESHOLDS, DEFAULT_MODEL, MODELS

    from ei_sim.world.models import CLASSES, WORLD_MODELS

    assert set(WORLD_MODELS) == set(MODELS) and len(CLASSES) == len(MODELS)  # a class a model
    assert TrialConfig().world.model == DEFAULT_MODEL and set(ACIM_THRESHOLDS) == set(WORLDS)
    for name, model in MODELS.items():  # every model is a valid config value, and its body is the robot's
        cfg = replace(TrialConfig(), world=replace(TrialConfig().world, model=name))
        assert cfg.world.body == model.body
    from ei_coordination.fsm import TaskParams
    from ei_coordination.methods.core import MethodParams

    tb, sv = world_config("teambots"), world_config("solver")
    assert TaskParams.from_config(tb.world, tb.robot).heading_drive == 1
    assert TaskParams.from_config(sv.world, sv.robot)[:] != TaskParams.from_config(tb.world, tb.robot)[:]
    assert (MethodParams.from_config(sv.world, sv.robot).heading_drive,
            MethodParams.from_config(sv.world, sv.robot).arm_approach) == (0, 0)
