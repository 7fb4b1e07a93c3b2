"""Sweep specs: the presets, the format, and every way a spec can be wrong.

A bad spec must fail *before any trial runs*: the command-line tests check exit
status 2, a one-line message, and that the output directory was never created.
"""

from __future__ import annotations

import json
import socket
import textwrap
from pathlib import Path

import pytest

from ei_coordination.config import selector_names
from ei_sim.cli import main as cli
from ei_sim.experiments.spec import SpecError, config_hash, load_spec, locate, parse_spec, preset_names

TINY = """
name = "tiny"
robots = [3]
selectors = ["repel"]
costs = ["none"]
trials = 2
duration_s = 30
checkpoints_s = [15, 30]
"""


def spec_of(text: str, fmt: str = "toml"):
    return parse_spec(textwrap.dedent(text), fmt=fmt, source=f"test.{fmt}")


# ------------------------------------------------------------------ presets


def test_presets_are_the_papers_setups():
    assert {"fig2a", "fig2b", "fig2c", "quick"} <= set(preset_names())
    sizes = [3, 5, 15, 25, 35, 39]
    aligned = {"aei", "aei-oracle"}  # beyond the paper (docs/aei.md), beside the paper's
    expect = {"fig2a": ({"none"}, {"ei", "acim", "rnd", "noise", "aggression", "repel"} | aligned),
              "fig2b": ({"known"}, {"ei", "ei-nofuel", "acim", "acim-nofuel"} | aligned),
              "fig2c": ({"unknown"}, {"ei", "acim"} | aligned)}
    for name, (costs, selectors) in expect.items():
        s = load_spec(name)
        assert s.source == f"preset:{name}"
        assert sorted({p.robots for p in s.points}) == sizes
        assert {p.cost for p in s.points} == costs
        assert {p.selector for p in s.points} == selectors
        assert s.seeds == tuple(range(30))
        assert s.duration_s == 1200.0 and {600.0, 1200.0} <= set(s.checkpoints_s)
        assert len(s) == len(sizes) * len(selectors) * 30
    # the three panels share their settings, so their tables can be merged
    assert len({load_spec(n).config_hash for n in expect}) == 1


def test_quick_has_the_same_shapes_small():
    q = load_spec("quick")
    full = {(p.cost, p.selector) for n in ("fig2a", "fig2b", "fig2c") for p in load_spec(n).points}
    mine = {(p.cost, p.selector) for p in q.points}
    assert mine <= full and {c for c, _ in mine} == {"none", "known", "unknown"}
    assert len(q) <= 60 and q.duration_s <= 120


# ------------------------------------------------------------------ format


def test_trials_and_seed_base_give_the_same_seeds_to_every_point():
    s = spec_of("""
        robots = [3, 5]
        selectors = ["ei", "repel"]
        costs = ["none", "known"]
        trials = 3
        seed_base = 10
        duration_s = 60
    """)
    assert s.seeds == (10, 11, 12)
    assert len(s.points) == 8 and len(s) == 24
    for p in s.points:
        assert [t.seed for t in s.trials() if t.point == p] == [10, 11, 12]
    assert s.checkpoints_s == (60.0,)  # default: the config's checkpoints inside the trial, else the end


def test_explicit_seeds_and_overrides():
    s = spec_of("""
        robots = [3]
        selectors = ["ei"]
        costs = ["unknown"]
        seeds = [7, 3]
        duration_s = 40
        checkpoints_s = [20, 40]
        [config.cost]
        unknown_multiplier = 5.0
        [config.learning]
        rho = 0.5
    """)
    assert s.seeds == (7, 3)
    t = s.trials()[0]
    assert t.cfg.cost.unknown_multiplier == 5.0 and t.cfg.learning.rho == 0.5
    assert t.cfg.cost.scenario == "unknown" and t.cfg.duration_s == 40.0
    assert t.cfg.checkpoints_s == (20.0, 40.0)


def test_yaml_and_toml_give_the_same_sweep():
    toml = spec_of(TINY)
    yaml = spec_of("""
        name: tiny
        robots: [3]
        selectors: [repel]
        costs: [none]
        trials: 2
        duration_s: 30
        checkpoints_s: [15, 30]
    """, fmt="yaml")
    assert toml.trials() == yaml.trials() and toml.config_hash == yaml.config_hash


def test_grid_blocks_hold_several_products():
    s = spec_of("""
        robots = [3, 5]
        trials = 1
        duration_s = 30
        [[grid]]
        costs = ["none"]
        selectors = ["ei", "repel"]
        [[grid]]
        costs = ["unknown"]
        selectors = ["ei"]
        robots = [3]
    """)
    assert [p.label for p in s.points] == ["none/ei/3", "none/ei/5", "none/repel/3", "none/repel/5",
                                          "unknown/ei/3"]


def test_config_hash_covers_settings_not_the_grid_axes():
    a, b = spec_of(TINY), spec_of(TINY + "\n[config.world]\npuck_speed = 0.2\n")
    assert a.config_hash != b.config_hash
    c = spec_of(TINY.replace('"repel"', '"ei", "rnd"').replace('["none"]', '["none", "known"]'))
    assert a.config_hash == c.config_hash
    assert spec_of(TINY.replace("duration_s = 30", "duration_s = 31")).config_hash != a.config_hash
    t = a.trials()[0]
    assert t.key == ("3", "repel", "none", "0", a.config_hash)
    assert config_hash(t.cfg) == a.config_hash  # the hash ignores robots/selector/scenario


def test_config_file_is_relative_to_the_spec(tmp_path: Path):
    (tmp_path / "base.toml").write_text("[world]\nmoving_pucks = 5\n")
    (tmp_path / "s.toml").write_text(TINY + 'config_file = "base.toml"\n')
    s = load_spec(str(tmp_path / "s.toml"))
    assert s.base.world.moving_pucks == 5 and s.name == "tiny"


def test_a_file_wins_over_a_preset_and_unknown_names_list_presets(tmp_path: Path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "quick").write_text(TINY)
    assert locate("quick")[2] == "quick"
    with pytest.raises(SpecError, match="presets: calibrate, fig2a, fig2b, fig2c, quick, where-ei-works"):
        locate("no-such-sweep")


# ------------------------------------------------------------------ bad specs

BAD = {
    "unknown key": (TINY + "colour = 1\n", "unknown key 'colour'"),
    "unknown selector": (TINY.replace('"repel"', '"best"'), "unknown selector 'best'"),
    "unknown cost": (TINY.replace('["none"]', '["free"]'), "unknown cost scenario 'free'"),
    "empty robots": (TINY.replace("[3]", "[]"), "robots is empty"),
    "empty selectors": (TINY.replace('["repel"]', "[]"), "selectors is empty"),
    "negative trials": (TINY.replace("trials = 2", "trials = -3"), "trials must be in [1, 1000000]"),
    "zero trials": (TINY.replace("trials = 2", "trials = 0"), "trials must be in [1, 1000000]"),
    "float trials": (TINY.replace("trials = 2", "trials = 2.5"), "trials must be an integer"),
    "no trials": (TINY.replace("trials = 2", ""), "missing 'trials'"),
    "trials and seeds": (TINY + "seeds = [1]\n", "either 'trials'"),
    "negative seed": (TINY.replace("trials = 2", "seeds = [1, -1]"), "seeds must be integers in [0, 2**63)"),
    "duplicate robots": (TINY.replace("[3]", "[3, 3]"), "lists 3 twice"),
    "robot count zero": (TINY.replace("[3]", "[0]"), "group sizes must be >= 1"),
    "too many robots": (TINY.replace("[3]", "[500]"), "do not fit"),
    "bool robots": (TINY.replace("[3]", "[true]"), "must be an integer"),
    "checkpoint past end": (TINY.replace("[15, 30]", "[15, 60]"), "outside the trial"),
    "negative duration": (TINY.replace("duration_s = 30", "duration_s = -1"), "duration_s must be"),
    "override unknown key": (TINY + "[config.world]\ncolour = 1\n", "unknown key 'colour'"),
    "override unknown section": (TINY + "[config.paint]\nx = 1\n", "unknown section or key 'paint'"),
    "override bad value": (TINY + "[config.learning]\nrho = 7.0\n", "learning.rho"),
    "override of a grid axis": (TINY + "[config.cost]\nscenario = 'known'\n", "cost.scenario"),
    "override robots": (TINY + "[config.trial]\nrobots = 4\n", "must not set 'robots'"),
    "grid block key": (TINY + "[[grid]]\nselector = ['ei']\n", "unknown key 'selector'"),
    "duplicate point": (TINY.replace('robots = [3]\nselectors = ["repel"]\ncosts = ["none"]\n', "")
                        + '[[grid]]\nrobots=[3]\nselectors=["ei"]\ncosts=["none"]\n'
                        + '[[grid]]\nrobots=[3, 5]\nselectors=["ei"]\ncosts=["none"]\n',
                        "none/ei/3 is already"),
    "malformed": ("robots = [3", "malformed TOML"),
    "missing file": (None, "no sweep spec file or preset named"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_specs_fail_before_any_trial(case: str, tmp_path: Path, capsys):
    text, message = BAD[case]
    spec = tmp_path / "s.toml"
    if text is not None:
        spec.write_text(text)
    out = tmp_path / "out"
    status = cli.main(["sweep", str(spec), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith("ei-forage: error: ") and err.count("\n") == 1, err
    assert message in err
    assert not out.exists()  # nothing was written, nothing ran


def test_bad_command_line_values_exit_2(tmp_path: Path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(TINY)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "0"]) == 2
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "two"]) == 2
    assert not out.exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_fails_fast_with_exit_2(tmp_path: Path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(TINY)
    out = tmp_path / "out"
    address = f"tcp://127.0.0.1:{_free_port()}"
    status = cli.main(["sweep", str(spec), "--out", str(out), "--scheduler", address,
                       "--connect-timeout", "1", "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2 and "cannot reach Dask scheduler" in err and err.count("\n") == 1
    assert not out.exists()


def test_dry_run_prints_the_plan(tmp_path: Path, capsys):
    assert cli.main(["sweep", "fig2c", "--dry-run", "--out", str(tmp_path / "o")]) == 0
    text = capsys.readouterr().out
    assert "24 points x 30 seeds = 720 trials" in text and "0 done, 720 to run" in text
    assert not (tmp_path / "o").exists()


def test_every_selector_is_accepted():
    s = spec_of(TINY.replace('["repel"]', "[" + ", ".join(f'"{x}"' for x in selector_names()) + "]"))
    assert {p.selector for p in s.points} == set(selector_names())


@pytest.mark.parametrize("address", ["bogus://x", "tcp://hostonly", "localhost"])
def test_malformed_scheduler_addresses_exit_2(address: str, tmp_path: Path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(TINY)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "--out", str(out), "--scheduler", address]) == 2
    assert "bad Dask scheduler address" in capsys.readouterr().err
    assert not out.exists()


def _thresholds_file(tmp_path: Path, name: str, bounds: list[float]) -> Path:
    """A copy of the shipped thresholds with the fuel-aware variant's bounds replaced."""
    from importlib import resources

    data = json.loads(resources.files("ei_coordination").joinpath("data/acim_thresholds.json").read_text())
    data["fuel_aware"] = {"bounds": bounds, "methods": ["noise", "aggression", "repel"][: len(bounds) + 1]}
    p = tmp_path / name
    p.write_text(json.dumps(data))
    return p


def test_acim_trials_hash_their_thresholds_too(tmp_path: Path):
    a = _thresholds_file(tmp_path, "a.json", [0.1])
    b = _thresholds_file(tmp_path, "b.json", [0.2])
    text = TINY.replace('["repel"]', '["repel", "acim"]')
    sa = spec_of(text + f"[config.acim]\nthresholds_file = '{a}'\n")
    b.replace(a)  # same path, other content: only the thresholds digest can tell them apart
    sb = spec_of(text + f"[config.acim]\nthresholds_file = '{a}'\n")
    assert sa.config_hash == sb.config_hash and sa.acim_hash != sb.acim_hash
    assert {t.cfg.selector: t.config_hash for t in sa.trials()} == {"repel": sa.config_hash,
                                                                     "acim": sa.acim_hash}
    assert sa.thresholds is not None and spec_of(TINY).thresholds is None


def test_a_bad_thresholds_file_fails_before_any_trial(tmp_path: Path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(TINY.replace('["repel"]', '["acim"]') + "[config.acim]\nthresholds_file = 'nope.json'\n")
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    assert "nope.json" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_vary_makes_every_combination_with_its_own_hash():
    text = TINY + '\n[vary]\n"robot.conflict_range" = [0.6, 1.0]\n"world.home_at" = [[0.5, 0.5], [0.1, 0.1]]\n'
    spec = parse_spec(text)
    assert len(spec.variants) == 4 and len(spec) == 4 * len(spec.points) * len(spec.seeds)
    combos = [(v.base.robot.conflict_range, v.base.world.home_at) for v in spec.variants]
    assert combos == [(0.6, (0.5, 0.5)), (0.6, (0.1, 0.1)), (1.0, (0.5, 0.5)), (1.0, (0.1, 0.1))]
    assert len({v.config_hash for v in spec.variants}) == 4
    trials = spec.trials()
    assert {t.config_hash for t in trials} == spec.hashes
    assert {t.cfg.robot.conflict_range for t in trials} == {0.6, 1.0}


@pytest.mark.parametrize("vary, needle", [
    ('"robot.conflict_range" = []', "non-empty list"),
    ('"conflict_range" = [0.6]', "SECTION.FIELD"),
    ('"cost.scenario" = ["known"]', "cost.scenario"),
    ('"robot.no_such" = [1]', "unknown key"),
    ('"robot.conflict_range" = [-1.0]', "conflict_range"),
    ('"robot.conflict_range" = [0.6, 0.6]', "twice"),
])
def test_bad_vary_tables_are_one_line_errors(vary, needle):
    with pytest.raises(SpecError, match=needle):
        parse_spec(TINY + "\n[vary]\n" + vary + "\n")
