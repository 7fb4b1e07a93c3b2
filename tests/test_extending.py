"""A selector is one module: written in a temporary file, imported, and nothing else of the
project edited, it is a valid config value, runs a trial, and shows up in the tables."""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import replace

import pytest

from ei_coordination.config import ConfigError, TrialConfig, selector_names
from ei_coordination import plugins
from ei_coordination.selectors import registry
from ei_msgs_py.records import Method

TOY = '''
"""A toy selector: Repel at even-numbered conflicts, Noise at odd ones; it learns nothing."""
from ei_coordination.selectors.registry import SelectorSpec, register
from ei_msgs_py.records import Method


class Alternate:
    name = "toy-alternate"

    def __init__(self):
        self.count = 0

    def choose(self, draw, tick, timeline):
        self.count += 1
        return Method.REPEL if self.count % 2 else Method.NOISE

    def observe(self, event):
        event.q = {"count": float(self.count)}


register(SelectorSpec("toy-alternate", lambda cfg, needs: Alternate(), label="Toy", order=5))
'''


@pytest.fixture
def toy_selector(tmp_path, monkeypatch):
    monkeypatch.setattr(registry, "_SPECS", dict(registry._SPECS))  # undone after the test
    path = tmp_path / "toy_selector.py"
    path.write_text(TOY)
    spec = importlib.util.spec_from_file_location("toy_selector", path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "toy_selector", module)
    spec.loader.exec_module(module)
    return "toy-alternate"


def test_an_unknown_selector_is_refused_before_it_is_registered():
    with pytest.raises(ConfigError, match="unknown selector"):
        TrialConfig(selector="toy-alternate").validate()


def test_a_selector_in_one_module_runs_a_trial(toy_selector):
    from ei_sim.experiments.analyze import _sel_rank, selector_label
    from ei_sim.world.runner import run_trial

    assert selector_names()[0] == toy_selector  # order 5: first in the tables
    assert selector_label(toy_selector) == "Toy" and _sel_rank(toy_selector) < _sel_rank("ei")
    cfg = replace(TrialConfig(), robots=5, selector=toy_selector, duration_s=120.0,
                  checkpoints_s=(120.0,)).validate()
    result = run_trial(cfg, seed=3)
    events = sorted(result.events, key=lambda e: (e.robot, e.index))
    assert len(events) > 4
    by_robot: dict[int, list] = {}
    for e in events:
        by_robot.setdefault(e.robot, []).append(e)
    for evs in by_robot.values():  # each robot alternates Repel, Noise, Repel, ...
        assert [e.method for e in evs] == [Method.REPEL if k % 2 == 0 else Method.NOISE
                                           for k in range(len(evs))]
    assert result.summary.selector == toy_selector


def test_a_broken_installed_plugin_is_skipped_with_one_line(monkeypatch, capsys):
    class BrokenEntryPoint:
        name, value = "broken", "nowhere.module:register"

        def load(self):
            raise ImportError("No module named 'nowhere'")

    monkeypatch.setattr(registry, "_SPECS", dict(registry._SPECS))
    monkeypatch.setattr(registry, "_loaded", False)
    monkeypatch.setattr(plugins.metadata, "entry_points",
                        lambda group: [BrokenEntryPoint()] if group == registry.ENTRY_POINT_GROUP else [])
    assert "ei" in registry.names()  # the built-in selectors are all there
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "selector plugin 'broken'" in err and "not loaded" in err


# ------------------------------------------------------------------ a method in one module

TOY_METHOD = '''
"""A toy method, Wait: stand still until no collision has been pending for clear_ticks
ticks (the common timeout still applies); it burns 0.25 units a second."""
from numba import njit

from ei_coordination.methods import register


@njit(cache=True, inline="always")
def advance(r, p, x, y, th, fuel, seen, is_clear):
    return is_clear


@njit(cache=True, inline="always")
def command(r, p, theta, target, task_v, task_w, u):
    return 0.0, 0.0, 0.0, 0


register("wait", advance=advance, command=command, rate=0.25, color="#2ca02c",
         rgba=(0.2, 0.7, 0.2, 1.0))
'''


def _sim(tmp_path, *args, plugin: str | None):
    import json
    import os
    import subprocess

    env = dict(os.environ)
    env.pop("EI_FORAGING_PLUGINS", None)
    if plugin is not None:
        env["EI_FORAGING_PLUGINS"] = plugin
    out = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "sim", *args], env=env,
                         capture_output=True, text=True, timeout=300)
    return out.returncode, (json.loads(out.stdout) if out.returncode == 0 else None), out.stderr


def test_a_method_in_one_module_runs_a_trial(tmp_path):
    """The toy method, written to a temporary file and named in EI_FORAGING_PLUGINS (nothing
    of the project edited), is a fixed selector of its own, one of RND's choices, a column
    of the summary and of the events, and its robots really stand still while they wait."""
    import json

    plugin = tmp_path / "toy_wait.py"
    plugin.write_text(TOY_METHOD)
    common = ["--robots", "5", "--duration", "120", "--seed", "3", "--json", "--cost", "known"]
    code, summary, err = _sim(tmp_path, *common, "--selector", "wait", "--events",
                              str(tmp_path / "wait.jsonl"), plugin=str(plugin))
    assert code == 0, err
    events = [json.loads(line) for line in (tmp_path / "wait.jsonl").read_text().splitlines()]
    assert len(events) > 4 and {e["method"] for e in events} == {"wait"}
    assert summary["selector"] == "wait"
    assert set(summary["method_uses"]) == {"noise", "aggression", "repel", "wait"}
    assert summary["method_uses"]["wait"] == len(events)

    code, rnd, err = _sim(tmp_path, *common, "--selector", "rnd", "--duration", "300",
                          "--events", str(tmp_path / "rnd.jsonl"), plugin=str(plugin))
    assert code == 0, err
    used = {json.loads(line)["method"] for line in (tmp_path / "rnd.jsonl").read_text().splitlines()}
    assert used == {"noise", "aggression", "repel", "wait"}  # RND's action set grew by one

    # its command is the one the world gets: while a robot waits, it is told to stand still
    probe = """
import numpy as np
from dataclasses import replace
from ei_coordination.config import TrialConfig
from ei_msgs_py.records import Method
from ei_sim.world.runner import HeadlessLoop, build
cfg = replace(TrialConfig(), robots=5, selector="wait", duration_s=120.0, checkpoints_s=(120.0,)).validate()
loop = HeadlessLoop(*build(cfg, 3))
waiting = 0
for _ in range(cfg.ticks):
    loop.tick()
    mask = loop.command.method == int(Method.parse("wait"))
    waiting += int(mask.sum())
    assert np.all(loop.command.v[mask] == 0.0) and np.all(loop.command.w[mask] == 0.0)
from ei_coordination.config import flatten, from_mapping
assert cfg.cost.wait_rate == 0.25 and flatten(cfg)["cost.wait_rate"] == 0.25  # its own rate, a config key
assert from_mapping({"cost": {"wait_rate": 1.5}}).cost.nominal_rates() == (0.5, 1.0, 2.0, 1.5)
print(int(Method.parse("wait")), waiting)
"""
    import os
    import subprocess

    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=300, env={**os.environ, "EI_FORAGING_PLUGINS": str(plugin)})
    assert out.returncode == 0, out.stderr
    code_, waiting = map(int, out.stdout.split())
    assert code_ == 3 and waiting > 50  # the fourth method; many robot-ticks of waiting

    # without the plugin there is no such method, and no such selector
    code, _, err = _sim(tmp_path, *common, "--selector", "wait", plugin=None)
    assert code == 2 and err.count("\n") == 1 and "unknown selector" in err


def test_a_plugin_that_cannot_load_is_one_line(tmp_path):
    missing = tmp_path / "nowhere.py"
    code, _, err = _sim(tmp_path, "--robots", "3", "--duration", "5", plugin=str(missing))
    assert code == 2 and err.count("\n") == 1 and "EI_FORAGING_PLUGINS" in err, err
    broken = tmp_path / "broken.py"
    broken.write_text("raise RuntimeError('boom')\n")
    code, _, err = _sim(tmp_path, "--robots", "3", "--duration", "5", plugin=str(broken))
    assert code == 2 and err.count("\n") == 1 and "boom" in err, err


def test_a_method_registered_after_the_kernels_is_refused():
    from numba import njit

    from ei_coordination.methods import core, register  # noqa: F401  (core builds the kernels)

    @njit
    def advance(r, p, x, y, th, fuel, seen, is_clear):
        return True

    with pytest.raises(RuntimeError, match="EI_FORAGING_PLUGINS"):
        register("late", advance=advance, command=advance)
    assert "late" not in [m.label for m in Method]


# ------------------------------------------------------------------ Method, an IntEnum


def test_method_is_an_intenum_and_behaves_as_one():
    from enum import IntEnum

    class Reference(IntEnum):  # the same members, as Python makes an IntEnum
        NOISE = 0
        AGGRESSION = 1
        REPEL = 2

    assert isinstance(Method.NOISE, IntEnum) and issubclass(Method, IntEnum)
    builtin = [m for m in Method if m < 3]
    assert [(m.name, m.value) for m in builtin] == [(m.name, m.value) for m in Reference]
    assert (2 in Method, Method.REPEL in Method, "repel" in Method, [] in Method) == (True, True, False, False)
    assert 99 not in Method
    assert Method(1) is Method.AGGRESSION and Method["REPEL"] is Method.REPEL
    assert (str(Method.REPEL), f"{Method.REPEL}", repr(Method.REPEL)) == \
        (str(Reference.REPEL), f"{Reference.REPEL}", repr(Reference.REPEL).replace("Reference", "Method"))
    assert Method.REPEL == 2 and hash(Method.REPEL) == hash(2) and {2: "x"}[Method.REPEL] == "x"
    assert Method.parse("Repel") is Method.REPEL and Method.REPEL.label == "repel"
    with pytest.raises(ValueError, match="not a valid Method"):
        Method(99)
    import pickle

    assert pickle.loads(pickle.dumps(Method.AGGRESSION)) is Method.AGGRESSION


def test_a_methods_colours_are_given_once():
    assert Method.register("noise") is Method.NOISE  # a look-up
    assert Method.register("noise", Method.NOISE.color, Method.NOISE.rgba) is Method.NOISE  # the same: fine
    with pytest.raises(ValueError, match="colours already"):
        Method.register("noise", "#000000", (0.0, 0.0, 0.0, 1.0))  # another: refused, not ignored
    assert Method.NOISE.color == "#d4a017"


def test_a_methods_fuel_rate_is_its_own_and_keeps_the_flattened_names():
    from ei_coordination.config import flatten, from_mapping
    from ei_coordination.methods import registry as methods

    cost = TrialConfig().cost
    assert cost.rates == tuple((s.label, s.rate) for s in methods.specs())
    assert [k for k in flatten(TrialConfig()) if k.startswith("cost.")] == [
        "cost.scenario", "cost.fuel_capacity", "cost.motion_rate", "cost.noise_rate",
        "cost.aggression_rate", "cost.repel_rate", "cost.unknown_multiplier"]
    assert (cost.noise_rate, cost.aggression_rate, cost.repel_rate) == (0.5, 1.0, 2.0)
    cfg = from_mapping({"cost": {"repel_rate": 3.5}})
    assert cfg.cost.nominal_rates() == (0.5, 1.0, 3.5) and from_mapping(flatten_nested(cfg)) == cfg
    with pytest.raises(ConfigError, match="unknown key 'hover_rate'"):
        from_mapping({"cost": {"hover_rate": 1.0}})
    with pytest.raises(ConfigError, match="cost.noise_rate must be >= 0"):
        from_mapping({"cost": {"noise_rate": -1.0}}).validate()


def flatten_nested(cfg):
    from ei_coordination.config import to_mapping

    return to_mapping(cfg)
