"""Hostile or careless configs (issue 14, "Configs are bounded"): each ends with one line
on stderr and exit status 2 before any trial runs, quoting at most a short excerpt of the
value; none is a traceback, a hang or a memory blow-up."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ei_sim.cli import main as cli

SIM = ["sim", "--duration", "5", "--json", "--no-progress"]


def run_main(args: list[str], capsys) -> tuple[int, str]:
    try:
        status = cli.main(args)
    except SystemExit as e:  # argparse's own errors
        status = e.code
    captured = capsys.readouterr()
    assert captured.out == "", captured.out
    return status, captured.err


@pytest.mark.parametrize("setting, needle", [
    ("world.dt=1e-300", "world.dt must be a number in [0.0001, 10], got 1e-300"),
    ("world.dt=1e308", "world.dt must be a number in [0.0001, 10]"),
    ("world.arena_size=1e308", "world.arena_size must be a number in [0.1, 10000]"),
    ("world.vision_range=1e308", "world.vision_range must be a number in"),
    (f"robot.clear_ticks={2 ** 70}", "robot.clear_ticks must be a number in [1, 1e+06]"),
    ("checkpoints_s=[nan]", "checkpoints must be non-negative seconds"),
    ("checkpoints_s=[1e300]", "each at most 1e+07 s"),
    ("world.stationary_pucks=1000000000", "world.stationary_pucks must be a number in [0, 100000]"),
    ("world.dt=nan", "world.dt must be > 0, got nan"),
    ("cost.fuel_capacity=inf", "cost.fuel_capacity must be > 0, got inf"),
])
def test_out_of_range_values_are_refused(setting, needle, capsys):
    status, err = run_main(SIM + ["--set", setting], capsys)
    assert status == 2 and err.count("\n") == 1 and needle in err, err


def test_a_trial_that_would_never_end_is_refused(capsys):
    status, err = run_main(["sim", "--duration", "1e300", "--json"], capsys)
    assert status == 2 and "duration_s must be a number in [0.001, 1e+07]" in err


def test_memory_that_cannot_exist_is_refused_before_anything_is_built(capsys):
    """The ROS graph's simulator senses densely: a world whose all-robot observation would
    take more than 4 GiB is refused by launch before any process starts (the headless
    runner senses row by row: no such limit)."""
    status, err = run_main(["launch", "--robots", "20000", "--set", "world.arena_size=10000",
                            "--set", "world.moving_pucks=100000", "--duration", "1"], capsys)
    assert status == 2 and "GiB" in err and err.count("\n") == 1, err


@pytest.mark.parametrize("seed", ["-1", str(2 ** 63), "1e3"])
def test_seeds_are_non_negative_integers_below_2_63(seed):
    r = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "sim", "--seed", seed, "--duration", "5"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr


def _bomb(path: Path) -> Path:
    lines = ['a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    for i in range(1, 9):
        prev, cur = chr(96 + i), chr(97 + i)
        lines.append(f"{cur}: &{cur} [" + ", ".join([f"*{prev}"] * 9) + "]")
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("name, content, needle", [
    ("utf16.toml", "robots = 3\n".encode("utf-16"), "is binary, not text"),
    ("latin1.toml", "# caf\xe9\nrobots = 3\n".encode("latin-1"), "is not UTF-8 text"),
    ("random.yaml", bytes(range(256)) * 4, "is binary, not text"),
    ("dup.json", b'{"robots": 3, "robots": 4}', "duplicate key 'robots'"),
    ("dup.yaml", b"world:\n  dt: 0.1\n  dt: 0.2\n", "duplicate key 'dt' (line 3)"),
    ("dup.toml", b"robots = 3\nrobots = 4\n", "malformed config file"),
    ("deep.json", b"[" * 100_000 + b"]" * 100_000, "malformed config file"),
    ("big.toml", b"# " + b"x" * (1 << 20) + b"\n", "is larger than 1024 KiB"),
])
def test_bad_config_files(tmp_path, capsys, name, content, needle):
    f = tmp_path / name
    f.write_bytes(content)
    status, err = run_main(SIM + ["--config", str(f)], capsys)
    assert status == 2 and err.count("\n") == 1 and needle in err, err


def test_yaml_alias_bombs_are_refused_at_once(tmp_path, capsys):
    status, err = run_main(SIM + ["--config", str(_bomb(tmp_path / "bomb.yaml"))], capsys)
    assert status == 2 and "YAML anchors and aliases are not accepted" in err


def test_an_endless_device_is_refused_before_it_is_read(capsys):
    """Once read a megabyte deep; since issue 25 a device is refused before it is opened
    (a FIFO would have blocked the open)."""
    status, err = run_main(SIM + ["--config", "/dev/zero"], capsys)
    assert status == 2 and "is a device, not a regular file" in err


def test_error_lines_quote_only_an_excerpt(capsys):
    status, err = run_main(SIM + ["--set", "world.model=" + "x" * 10_000], capsys)
    assert status == 2 and len(err) < 300, len(err)


def test_binary_thresholds_and_specs_are_one_line(tmp_path, capsys):
    junk = tmp_path / "junk.json"
    junk.write_bytes(bytes(range(256)) * 8)
    status, err = run_main(SIM + ["--selector", "acim", "--set", f'acim.thresholds_file="{junk}"'], capsys)
    assert status == 2 and "ACIM thresholds file" in err and "binary" in err
    spec = tmp_path / "junk.toml"
    spec.write_bytes(bytes(range(256)) * 8)
    status, err = run_main(["sweep", str(spec), "--dry-run"], capsys)
    assert status == 2 and "sweep spec" in err and "binary" in err


def test_a_sweep_of_a_trillion_trials_is_refused_before_it_is_listed(tmp_path, capsys):
    spec = tmp_path / "big.toml"
    spec.write_text('robots = [3]\nselectors = ["ei"]\ncosts = ["none"]\ntrials = 1000000000000\n')
    status, err = run_main(["sweep", str(spec), "--dry-run"], capsys)
    assert status == 2 and "trials must be in [1, 1000000]" in err
    spec.write_text('robots = [3, 5, 15]\nselectors = ["ei", "rnd"]\ncosts = ["none", "known"]\n'
                    'trials = 100000\n')
    status, err = run_main(["sweep", str(spec), "--dry-run"], capsys)
    assert status == 2 and "1200000 trials; a sweep may hold at most 1000000" in err


@pytest.mark.parametrize("settings, needle", [
    # found by scripts/fuzz.py: numpy's "high - low < 0" from the puck placement
    (["world.arena_size=0.9", "world.puck_radius=0.4"], "has no room for robots"),
    # and a rejection sampling that could never succeed (it looped for ever)
    (["world.puck_home_clearance=50"], "no room for pucks"),
    (["world.model=\"solver\"", "world.home_at=[0.5, 0.5]", "world.home_radius=2.4", "world.puck_radius=1.0"], "no room for pucks"),
])
def test_worlds_with_no_room_are_refused(settings, needle, capsys):
    argv = list(SIM)
    for s in settings:
        argv += ["--set", s]
    status, err = run_main(argv, capsys)
    assert status == 2 and err.count("\n") == 1 and needle in err, err


@pytest.mark.parametrize("value", ["[2.0, 0.5]", "[0.5]", "[0.5, 0.5, 0.5]", "[-0.1, 0.5]", '"corner"'])
def test_a_bad_home_point_is_refused(value, capsys):
    status, err = run_main(SIM + ["--set", f"world.home_at={value}"], capsys)
    assert status == 2 and err.count("\n") == 1 and "home_at" in err, err
