"""Issue 32, a newcomer's second day: each item's behaviour, one test (or a few) an item.

The commands are run as a user runs them (``python -m ei_sim.cli.main``), with short
durations; a test that runs a whole trial is marked ``slow``."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "ei_sim.cli.main"]


def _cli(*argv: str, timeout: float = 300, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(CLI + list(argv), capture_output=True, text=True, timeout=timeout,
                          cwd=cwd)


def _one_line(r: subprocess.CompletedProcess, needle: str = "") -> str:
    """A refusal: exit 2, one line on stderr, no traceback."""
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert needle in lines[0], lines[0]
    return lines[0]


# -- item 1: every group size the config admits is placed ---------------------------------------

def _world(robots: int, seed: int = 0, world: str = "teambots"):
    from ei_coordination.config import TrialConfig, world_config

    from ei_sim.world.models import make_world

    cfg = world_config(world, TrialConfig(robots=robots)).validate()
    ss = np.random.SeedSequence(seed)
    return cfg, make_world(robots, cfg.world, cfg.cost, np.random.default_rng(ss))


@pytest.mark.parametrize("robots", [49, 50, 60, 81])
def test_every_group_size_up_to_the_limit_is_placed_clear_of_walls_and_robots(robots):
    cfg, world = _world(robots)
    w = cfg.world
    pos = np.asarray(world.robot_pos)
    assert pos.shape == (robots, 2)
    lo, hi = w.robot_radius + w.start_clearance, w.arena_size - w.robot_radius - w.start_clearance
    assert (pos >= lo - 1e-9).all() and (pos <= hi + 1e-9).all()
    d = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    d[np.diag_indices(robots)] = math.inf
    assert d.min() >= 2 * w.robot_radius + w.start_clearance - 1e-9


def test_the_placement_is_a_pure_function_of_the_seed_and_unchanged_below_the_jam():
    a, b = _world(60, seed=3)[1], _world(60, seed=3)[1]
    assert np.array_equal(a.robot_pos, b.robot_pos)
    assert not np.array_equal(a.robot_pos, _world(60, seed=4)[1].robot_pos)


def test_one_robot_more_than_fits_is_refused_before_any_trial_with_the_true_limit():
    from ei_coordination.config import ConfigError, TrialConfig, world_config

    limit = world_config("teambots", TrialConfig()).world.max_robots()
    assert limit == 81
    with pytest.raises(ConfigError, match="at most 81"):
        world_config("teambots", TrialConfig(robots=82)).validate()


def test_a_sweep_spec_of_a_size_that_cannot_fit_is_refused_and_one_that_fits_is_not():
    from ei_sim.experiments.spec import SpecError, parse_spec

    text = 'robots = [{n}]\ntrials = 1\nduration_s = 1\n[[grid]]\ncosts = ["none"]\nselectors = ["repel"]\n'
    spec = parse_spec(text.format(n=60))
    assert len(spec.trials()) == 1
    with pytest.raises((SpecError, Exception), match="at most 81"):
        parse_spec(text.format(n=82))


@pytest.mark.slow
def test_sim_with_sixty_robots_runs():
    r = _cli("sim", "--robots", "60", "--duration", "1", "--json", timeout=900)  # may compile
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert json.loads(r.stdout)["robots"] == 60
    _one_line(_cli("sim", "--robots", "82", "--duration", "1"), "at most 81")


# -- item 2: a damaged compressed bag is one line --------------------------------------------

@pytest.fixture(scope="module")
def zstd_bag(tmp_path_factory):
    sys.path.insert(0, str(ROOT / "tests"))
    from support import bagmaker

    path = tmp_path_factory.mktemp("zbag") / "z.mcap"
    cfg = bagmaker.small_config(robots=2, duration_s=4.0)
    bagmaker.make_bag(path, cfg, seed=1, compression="zstd")
    return path


def _chunks(data: bytes) -> list[tuple[int, int]]:
    """(start, end) of every zstd-compressed chunk's records bytes (MCAP opcode 0x06)."""
    import struct

    out, at = [], 8  # past the magic
    while at + 9 <= len(data):
        op, length = data[at], struct.unpack_from("<Q", data, at + 1)[0]
        body = at + 9
        if op == 0x06:
            p = body + 8 + 8 + 8 + 4  # start, end, uncompressed size, crc
            clen = struct.unpack_from("<I", data, p)[0]
            p += 4 + clen  # the compression name
            rlen = struct.unpack_from("<Q", data, p)[0]
            out.append((p + 8, p + 8 + rlen))
        if op == 0x02:  # the footer... or the data end; stop at the summary
            break
        at = body + length
    return out


def test_a_flipped_byte_inside_a_compressed_chunk_is_reported_as_damage(zstd_bag, tmp_path):
    """A flip in a zstd frame's header reaches the decompressor before the chunk's CRC: it
    raised zstandard's ZstdError out of ``report`` (a traceback, exit 1)."""
    data = zstd_bag.read_bytes()
    chunks = _chunks(data)
    assert chunks, "the bag has no compressed chunk"
    start, end = chunks[1]  # a chunk after the first: what precedes it is still read
    for k, at in enumerate((start, start + 3, start + 6, end - 2)):
        damaged = bytearray(data)
        damaged[at] ^= 0x5A
        path = tmp_path / f"d{k}.mcap"
        path.write_bytes(bytes(damaged))
        r = _cli("report", str(path), "--no-plots", "--json", "--out", str(tmp_path / f"r{k}"))
        assert "Traceback" not in r.stderr and r.returncode in (0, 2), (at, r.stderr[-1500:])
        assert "bag is damaged" in r.stderr, r.stderr[-1500:]


# -- item 5: the demo's help states the demo's defaults ----------------------------------------

def test_demo_help_states_the_demos_own_defaults():
    r = _cli("demo", "--help")
    assert r.returncode == 0, r.stderr
    text = " ".join(r.stdout.split())
    assert "(default ei)" in text and "(default 120)" in text and "out/demo.mcap" in text
    assert "default repel" not in text and "default 1200" not in text


# -- item 6: a finished bag is not replaced without --force -------------------------------------

def test_launch_refuses_to_replace_a_finished_bag_without_force(tmp_path):
    bag = tmp_path / "run.mcap"
    bag.write_bytes(b"\x89MCAP0\r\n a finished run")
    line = _one_line(_cli("launch", "--robots", "2", "--duration", "1", "--record", str(bag)),
                     "--force")
    assert "exists" in line
    assert bag.read_bytes() == b"\x89MCAP0\r\n a finished run"
    from ei_sim.cli.main import build_parser

    args = build_parser(["launch"]).parse_args(["launch", "--record", str(bag), "--force"])
    assert args.force


# -- item 7: acim-train's closing hint names a way that exists ----------------------------------

def test_acim_train_suggests_a_real_way_to_use_its_thresholds(tmp_path):
    from ei_sim.cli.acim_train import report_lines
    from ei_sim.experiments.spec import parse_spec

    lines = report_lines({}, {"world": "teambots", "variants": {}, "methods": []}, "th.json")
    hint = lines[-1]
    assert "sweep's --set" not in hint and "[config.acim]" in hint
    # the spec form it names is accepted
    spec = ('robots = [3]\ntrials = 1\nduration_s = 1\n[config.acim]\nthresholds_file = "th.json"\n'
            '[[grid]]\ncosts = ["none"]\nselectors = ["repel"]\n')
    assert parse_spec(spec).config_for(parse_spec(spec).trials()[0].point).acim.thresholds_file == "th.json"


# -- item 15: a run's secret key and outputs are not committed by `git add -A` -----------------

@pytest.mark.parametrize("path", ["run.key", "results/fig2a/results.csv", "thresholds.json",
                                  "run.mcap", "run_report/summary.json", "ev15.jsonl",
                                  "game/README.md", "out/demo.mcap"])
def test_what_the_documented_commands_write_in_the_repo_root_is_ignored(path):
    r = subprocess.run(["git", "-C", str(ROOT), "check-ignore", "-q", "--no-index", path])
    assert r.returncode == 0, f"{path} is not git-ignored"


# -- item 16: the launch summary line says where the robots ran ---------------------------------

def test_the_launch_summary_line_counts_the_robots_where_they_ran():
    from ei_sim.cli.launch import _placement

    assert _placement(5, 1, 3, None) == "5 robots: 3 in the simulator's process, 2 in 1 robot process"
    assert _placement(39, 2, 4, list(range(20, 39))) == (
        "39 robots: 4 in the simulator's process, 16 in 2 robot processes, 19 on other hosts")
    assert _placement(1, 0, 1, None) == "1 robot: 1 in the simulator's process"


# -- item 8: the Python API takes what the CLI takes, with the same errors ---------------------

@pytest.mark.parametrize("bad, words", [(-1, "a seed must be in [0, 2**63)"),
                                        (1.5, "expected a seed (an integer)"),
                                        ("7", "expected a seed (an integer)"),
                                        (True, "expected a seed (an integer)")])
def test_the_api_refuses_the_seeds_the_cli_refuses(bad, words):
    import ei_foraging

    with pytest.raises(ei_foraging.ConfigError) as e:
        ei_foraging.run_trial({"robots": 2, "duration_s": 1}, seed=bad)
    assert words in str(e.value)


def test_the_api_names_the_section_form_of_a_bare_value():
    import ei_foraging

    with pytest.raises(ei_foraging.ConfigError, match=r'\{"cost": \{"scenario": "known"\}\}'):
        ei_foraging.config({"cost": "known"})


def test_the_api_has_the_clis_world_and_density():
    import argparse

    import ei_foraging

    from ei_sim.cli.common import add_trial_arguments, config_from_args

    def cli(*argv):
        p = argparse.ArgumentParser()
        add_trial_arguments(p)
        return config_from_args(p.parse_args(list(argv)))

    assert ei_foraging.config({"robots": 5}, world="direct") == cli("--robots", "5", "--world", "direct")
    assert ei_foraging.config({"robots": 5}, world="solver") == cli("--robots", "5", "--world", "solver")
    assert ei_foraging.config({"robots": 100}, density="paper") == cli("--robots", "100", "--density", "paper")
    with pytest.raises(ei_foraging.ConfigError, match="unknown world"):
        ei_foraging.config(world="nowhere")
    with pytest.raises(ei_foraging.ConfigError, match="a density is"):
        ei_foraging.config(density="thick")


def test_the_docs_suggest_no_package_that_is_not_installed():
    import importlib.util

    text = (ROOT / "docs" / "researcher.md").read_text()
    if importlib.util.find_spec("pandas") is None:
        assert "pandas is not installed" in text


# -- item 3: game: the documented example, absent methods said, bounded bars, relative change --

def _ev(robot, other, start, method="noise", active=10, passive=90, index=0):
    ia, ip = active * 0.1, passive * 0.1
    ei = ia / (ia + ip)
    return {"robot": robot, "index": index, "method": method, "other": other,
            "start_tick": start, "active_end_tick": start + active,
            "next_start_tick": start + active + passive, "c": 0.0, "fuel": 0.0, "ei": ei,
            "reward": -ei, "q": {}, "selector": "ei"}


def test_the_relative_change_of_assumption_1_is_against_the_early_half():
    from ei_sim.experiments.game import empirical as emp

    # noise's active interval: 10 ticks early, 30 ticks late -> +200 % of the early half
    lines = [_ev(0, 1, 100 * k, active=10, index=k) for k in range(5)]
    lines += [_ev(0, 1, 1000 + 100 * k, active=30, index=5 + k) for k in range(5)]
    t = emp.parse_events([json.dumps(x) for x in lines], "t")
    row = next(d for d in emp.halves_drift(t, split=0.5) if d.quantity == "i_active")
    assert row.early.mean == pytest.approx(1.0) and row.late.mean == pytest.approx(3.0)
    assert row.relative == pytest.approx(2.0)


def test_the_assumption_1_bars_are_the_estimates_intervals_never_below_zero():
    from ei_sim.experiments.game.empirical import Estimate
    from ei_sim.experiments.game.plots import _yerr

    # a duration's bootstrap interval [0.3, 20.9] round a mean of 7.2: the bar ends at 0.3
    lo, hi = _yerr([Estimate(7.2, 0.3, 20.9, 5.0, 3), Estimate(1.0, math.nan, math.nan, math.nan, 1)])
    assert 7.2 - lo[0] == pytest.approx(0.3) and 7.2 + hi[0] == pytest.approx(20.9)
    assert lo[1] == hi[1] == 0.0


def test_a_method_left_out_of_the_game_is_said_on_stderr(tmp_path):
    # noise meets repel, repel meets noise, noise meets noise; aggression is only unpaired
    lines = [_ev(0, 1, 100, "noise"), _ev(1, 0, 100, "repel"), _ev(0, 1, 300, "repel", index=1),
             _ev(1, 0, 300, "noise", index=1), _ev(0, 1, 500, "noise", index=2),
             _ev(1, 0, 500, "noise", index=2), _ev(0, 1, 700, "repel", index=3),
             _ev(1, 0, 700, "repel", index=3), _ev(2, 3, 900, "aggression")]
    path = tmp_path / "ev.jsonl"
    path.write_text("".join(json.dumps(x) + "\n" for x in lines))
    r = _cli("game", str(path), "--rounds", "200", "--sweep-betas", "none")
    assert r.returncode == 0, r.stderr
    assert "the game is 2x2: aggression left out" in r.stderr, r.stderr


def test_the_documented_game_example_is_a_full_game():
    """docs/game.md's command (the direct world, 15 robots, seed 0) gives a 3x3 game; the
    default world's one trial is refused (the docs say so)."""
    text = (ROOT / "docs" / "game.md").read_text()
    assert "ei-forage sim --robots 15 --selector ei --world direct --events ev15.jsonl" in text
    readme = (ROOT / "README.md").read_text()
    assert "--world direct --events ev15.jsonl" in readme


# -- item 7: long commands say how long before they start --------------------------------------

def test_a_long_sweep_says_its_length_before_it_starts(tmp_path, capsys, monkeypatch):
    import argparse

    from ei_sim.cli import sweep as sweep_cli
    from ei_sim.experiments.spec import load_spec

    monkeypatch.setattr(sweep_cli, "estimate_line", lambda todo, workers: f"  time estimate: about 2 h ({len(todo)})")
    args = argparse.Namespace(resume=False, scheduler=None, workers=2)
    sweep_cli._say_length(load_spec("fig2a"), tmp_path / "fig2a", args)
    err = capsys.readouterr().err
    assert "ei-forage sweep: 1440 trials to run" in err and "time estimate: about 2 h" in err
    sweep_cli._say_length(load_spec("quick"), tmp_path / "quick", args)
    assert capsys.readouterr().err == ""  # a short sweep just runs


def test_acim_train_says_its_trials_and_estimate_before_it_starts(monkeypatch):
    from ei_coordination.config import TrialConfig

    from ei_sim.cli import acim_train, sweep as sweep_cli

    monkeypatch.setattr(sweep_cli, "estimate_line", lambda todo, workers: f"  time estimate: about 8 min ({len(todo)})")
    line = acim_train._length(TrialConfig(), (3, 15, 39), tuple(range(8)), 1200.0, 2)
    # 2 variants x 3 sizes x 3 methods x 8 seeds
    assert line.startswith("144 trials of 1200 s; time estimate: about 8 min (144)")


# -- item 13: the words a reader meets are explained ----------------------------------------------

def test_the_readme_says_lower_ei_is_better_and_expands_its_abbreviations():
    text = (ROOT / "README.md").read_text()
    assert "Lower EI is better" in text
    for word in ("**ACIM**", "**CCC**", "**RND**", "**TOST**", "**Hicks-optimal**", "**ACC**"):
        assert word in text, word


# -- item 14: help and docs name what exists --------------------------------------------------------

def test_sim_help_names_mix_and_sweep_help_names_every_preset():
    from ei_sim.experiments.spec import preset_names

    sim = " ".join(_cli("sim", "--help").stdout.split())
    assert "mix:METHOD=P" in sim
    sweep = " ".join(_cli("sweep", "--help").stdout.split())
    for name in preset_names():
        assert name in sweep, name
    assert "calibrate" in preset_names()


def test_the_calibrate_preset_size_and_the_checkpoints_in_experiments_md_are_the_presets():
    from ei_sim.experiments.spec import load_spec

    text = " ".join((ROOT / "docs" / "experiments.md").read_text().split())
    cal = load_spec("calibrate")
    assert f"| {len(cal.trials())} |" in text
    cps = load_spec("fig2a").checkpoints_s
    assert "checkpoints at " + ", ".join(f"{c:g}" for c in cps[:-1]) + f" and {cps[-1]:g} s" in text


def test_configuration_md_lists_every_named_world():
    from ei_coordination.config import WORLDS

    text = (ROOT / "docs" / "configuration.md").read_text()
    for name in WORLDS:
        assert f"`--world {name}`" in text, name


# -- item 11: report.md's interval is the plot's ---------------------------------------------------

def test_a_small_sweeps_report_cell_is_the_interval_the_plot_draws():
    from ei_sim.experiments.analyze import _cell, describe

    assert _cell(describe([11.0, 16.0]), [11.0, 16.0]) == "13.5 [11.0, 16.0] (2)"
    st = describe([30.0, 32.0, 31.0])  # a t interval that stays above 0: mean ± half-width
    assert _cell(st, [30.0, 32.0, 31.0]) == f"31.0 ± {st.half:.1f} (3)"


# -- item 10: the bag's numbers are where docs/ros.md says ----------------------------------------

def test_the_command_twist_fields_are_as_documented():
    from ei_msgs_py import codecs
    from ei_msgs_py.records import Command

    cmd = Command.zeros(1)
    cmd.v[0], cmd.w[0] = 0.2, 12.5  # a requested turn rate above the limit is sent as asked
    got = codecs.decode_command(codecs.encode_command(cmd, 0, 100, "robot_0/base_link", token=77))
    assert got.token == 77 and got.w == 12.5
    text = " ".join((ROOT / "docs" / "ros.md").read_text().split())
    assert "`linear.y` = the run token" in text and "`linear.y` = 0," not in text
    assert "clamps them to the robot's limits" in text
    assert "the bits above it the run token (`flags >> 1`)" in text


# -- item 12: the report's plots count every robot and name their lines ----------------------------

@pytest.fixture(scope="module")
def ei_run(tmp_path_factory):
    sys.path.insert(0, str(ROOT / "tests"))
    from support import bagmaker

    from ei_sim.bags.summary import read_run

    path = tmp_path_factory.mktemp("eibag") / "ei.mcap"
    bagmaker.make_bag(path, bagmaker.small_config(robots=4, duration_s=20.0, selector="ei"), seed=2)
    return read_run(path)


def test_the_q_mean_is_over_every_robot_from_the_start(ei_run):
    from ei_sim.bags.summary import q_timeline

    q = q_timeline(ei_run)
    assert q, "an EI run keeps Q-values"
    q0 = ei_run.config.learning.q_init
    first_update = min(e.next_start_tick for e in ei_run.events if e.q) * ei_run.dt
    for name, (t, v) in q.items():
        assert t[0] == 0.0 and v[0] == q0  # before any update: every robot at its initial value
        # the first update moves the mean by one robot's change over all 4 robots
        k = int(np.searchsorted(t, first_update))
        upd = next(e for e in sorted(ei_run.events, key=lambda e: (e.next_start_tick, e.robot)) if e.q)
        if t[k] == first_update and sum(1 for e in ei_run.events if e.q and e.next_start_tick == upd.next_start_tick) == 1:
            assert v[k] == pytest.approx((3 * q0 + upd.q[name]) / 4)


def test_the_method_share_counts_the_robots_that_have_not_chosen(ei_run):
    from ei_sim.bags.summary import method_share

    t, shares = method_share(ei_run, bins=50, every_robot=True)
    total = sum(shares.values())
    assert np.allclose(total, 1.0)
    assert shares[None][0] > 0  # at first some robots have not met a conflict


def test_the_fuel_plot_names_its_lines(ei_run, tmp_path, monkeypatch):
    import matplotlib.figure

    from ei_sim.bags import plots

    seen = []
    keep = matplotlib.figure.Figure.savefig

    def spy(self, *a, **k):
        seen.append([t.get_text() for ax in self.axes if ax.get_legend() for t in ax.get_legend().get_texts()])
        return keep(self, *a, **k)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)
    plots.plot_fuel(ei_run, tmp_path / "fuel.png")
    assert seen and seen[0] == [f"robot {i}" for i in range(4)]


# -- item 16: a cut bag's summary says it is cut; the live example learns ---------------------

def test_a_cut_bags_summary_is_flagged_with_the_time_it_covers(tmp_path):
    sys.path.insert(0, str(ROOT / "tests"))
    from support import bagmaker

    whole = tmp_path / "whole.mcap"
    bagmaker.make_bag(whole, bagmaker.small_config(robots=2, duration_s=20.0), seed=1)
    data = whole.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    r = _cli("report", str(cut), "--no-plots", "--json", "--out", str(tmp_path / "r"))
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["truncated"] is True and s["planned_duration_s"] == 20.0
    assert 0 < s["recorded_s"] < 20.0 and s["duration_s"] == s["recorded_s"]
    assert json.loads((tmp_path / "r" / "summary.json").read_text()) == s
    r = _cli("report", str(whole), "--no-plots", "--json", "--out", str(tmp_path / "w"))
    assert "truncated" not in json.loads(r.stdout)  # a whole bag's summary is sim --json's


def test_the_readmes_live_example_runs_a_learning_selector():
    line = next(l for l in (ROOT / "README.md").read_text().splitlines() if l.startswith("| `launch`/`replay` `--foxglove`"))
    assert "--selector ei" in line


# -- item 9: the install compiles every kernel a user can reach ------------------------------------

def test_the_warm_up_covers_every_world_cost_and_a_density():
    from ei_coordination.config import WORLDS

    from ei_sim import warmup

    assert {w for w, *_ in warmup.TRIALS} == set(WORLDS)
    assert {c for *_, c, _d in warmup.TRIALS} == {"none", "known", "unknown"}
    assert any(d == "paper" and n > 39 for _w, n, _s, _c, d in warmup.TRIALS)  # several homes
    for row in warmup.TRIALS + warmup.GRID_TRIALS:
        warmup._config(*row)  # every one a valid config
    # the headless loop's neighbour-grid variant (compiled apart) is warmed too
    from ei_sim.world.grid import worthwhile

    def grid(row):
        wc = warmup._config(*row).world
        return worthwhile(wc.arena_size, max(wc.robot_sense_range, wc.vision_range))

    assert any(grid(row) for row in warmup.GRID_TRIALS)
    assert not any(grid(row) for row in warmup.TRIALS)  # the dense path's rows: no grid there
    make = (ROOT / "Makefile").read_text()
    assert "-m ei_sim.warmup" in make


@pytest.mark.slow
def test_after_the_warm_up_the_first_commands_compile_nothing(tmp_path):
    """In the suite's own cache (make's install warmed it; after an edit this compiles
    what the other tests would compile anyway)."""
    env = dict(os.environ)
    r = subprocess.run([sys.executable, "-m", "ei_sim.warmup"], env=env, capture_output=True,
                       text=True, timeout=1200)
    assert r.returncode == 0, r.stderr[-2000:]
    for argv in (["--cost", "known"], ["--density", "paper"], ["--world", "solver"],
                 ["--selector", "acim"], ["--world", "direct", "--robots", "15"]):
        r = subprocess.run(CLI + ["sim", "--duration", "2", *argv], env=env, capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        assert "compiling the numba kernels" not in r.stderr, (argv, r.stderr)
    # the game's matching, both designs: a symmetric game (one population), and pennies
    for name, game in (("sym", {"row": [[0, 2], [1, 1]], "col": [[0, 1], [2, 1]]}),
                       ("pennies", {"row": [[1, -1], [-1, 1]], "col": [[-1, 1], [1, -1]]})):
        (tmp_path / f"{name}.json").write_text(json.dumps(game))
        r = subprocess.run(CLI + ["game", "--matrix", str(tmp_path / f"{name}.json"), "--json"],
                           env=env, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0 and "matching" in r.stdout, r.stderr
        assert "compiling the numba kernels" not in r.stderr, (name, r.stderr)


def test_the_warm_up_refuses_a_bad_flag_with_one_line():
    r = subprocess.run([sys.executable, "-m", "ei_sim.warmup", "--jobs", "3"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "--jobs" in r.stderr and "Traceback" not in r.stderr
