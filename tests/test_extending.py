"""A selector is one module: written in a temporary file, imported, and nothing else of the
project edited, it is a valid config value, runs a trial, and shows up in the tables."""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import replace

import pytest

from ei_coordination.config import ConfigError, TrialConfig, selector_names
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
    monkeypatch.setattr(registry.metadata, "entry_points", lambda group: [BrokenEntryPoint()])
    assert "ei" in registry.names()  # the built-in selectors are all there
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "selector plugin 'broken'" in err and "not loaded" in err
