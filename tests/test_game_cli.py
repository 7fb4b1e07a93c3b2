"""`ei-forage game`: output, plots, and exit code 2 with one line on bad input."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np
import pytest

from ei_sim.experiments.game import empirical as emp
from ei_sim.cli import game as game_cli

FAST = ["--rounds", "600", "--population", "40", "--sweep-betas", "0.02,0.3",
        "--sweep-seeds", "1"]


def run_cli(argv, capsys):
    rc = game_cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture
def mp_json(tmp_path):
    p = tmp_path / "mp.json"
    p.write_text(json.dumps({"row": [[1, -1], [-1, 1]], "col": [[-1, 1], [1, -1]],
                             "labels": ["heads", "tails"]}))
    return p


@pytest.fixture
def events_file(tmp_path):
    return emp.write_events(tmp_path / "events.jsonl", emp.synthetic_events(
        emp.EXAMPLE_MIXED_EI_TABLE, n_robots=8, n_rounds=150, seed=1))


def test_matrix_json_output(mp_json, capsys):
    rc, out, err = run_cli(["--matrix", mp_json, "--json", *FAST], capsys)
    assert rc == 0, err
    report = json.loads(out)
    eqs = report["equilibria"]
    assert len(eqs) == 1
    assert set(eqs[0]) >= {"row", "col", "payoffs"}
    np.testing.assert_allclose(eqs[0]["row"], [0.5, 0.5])
    np.testing.assert_allclose(eqs[0]["col"], [0.5, 0.5])
    np.testing.assert_allclose(eqs[0]["payoffs"], [0, 0], atol=1e-12)
    assert eqs[0]["hicks_optimal"] is True
    assert report["matching"]["mode"] == "two-population"
    assert len(report["matching"]["exploration_sweep"]) == 2


def test_matrix_csv_text_output_and_plots(tmp_path, capsys):
    p = tmp_path / "coord.csv"
    p.write_text("2,0\n0,1\n")  # one block: symmetric coordination game
    rc, out, err = run_cli(["--matrix", p, "--out", tmp_path / "plots", *FAST], capsys)
    assert rc == 0, err
    assert "Nash equilibria (3" in out and "one-population" in out
    assert (tmp_path / "plots" / "population_shares.png").stat().st_size > 1000
    assert (tmp_path / "plots" / "exploration_sweep.png").exists()


def test_events_report(events_file, tmp_path, capsys):
    out_dir = tmp_path / "out"
    rc, out, err = run_cli([events_file, "--json", "--out", out_dir, *FAST], capsys)
    assert rc == 0, err
    r = json.loads(out)
    assert r["methods"] == ["noise", "aggression", "repel"]
    assert r["pairing"]["n_pairs"] == 4 * 150
    assert len(r["cells"]) == 9
    assert {"i_active", "i_passive", "c", "ei"} <= set(r["cells"][0])
    assert len(r["equilibria"]) == 3
    assert sum(not e["pure"] for e in r["equilibria"]) == 1
    assert r["eq5_8_check"]["max_abs_payoff_minus_T_rate_1_minus_ei"] < 1e-6
    assert r["eq5_8_check"]["same_equilibria_as_ei_game"] is True
    assert r["team_game"]["team_optimum"]["cells"]
    assert r["matching"]["mode"] == "one-population"
    halves = r["assumption1"]["halves"][str(events_file)]
    assert len(halves) == 3 * 4
    for name in ("population_shares.png", "exploration_sweep.png", "assumption1_halves.png"):
        assert (out_dir / name).exists()


def test_several_files_give_group_size_drift(tmp_path, capsys):
    files = [emp.write_events(tmp_path / f"n{n}.jsonl", emp.synthetic_events(
        emp.EXAMPLE_MIXED_EI_TABLE * s, n_robots=n, n_rounds=80, seed=n))
        for n, s in ((4, 1.0), (10, 1.2))]
    rc, out, err = run_cli([*files, "--json", "--out", tmp_path / "o", *FAST], capsys)
    assert rc == 0, err
    r = json.loads(out)
    assert r["source"]["group_sizes"] == [4, 10]
    assert len(r["assumption1"]["group_size"]) == 3 * 4
    assert (tmp_path / "o" / "assumption1_group_size.png").exists()
    rc, out, err = run_cli([*files, "--group-size", "5", "35", "--json", *FAST], capsys)
    assert rc == 0 and json.loads(out)["source"]["group_sizes"] == [5, 35]


def test_text_report_for_events(events_file, capsys):
    rc, out, err = run_cli([events_file, *FAST], capsys)
    assert rc == 0, err
    for needle in ("EI game (Table III)", "Nash equilibria", "Eqs. (5)-(8)", "Team game",
                   "Anonymous random matching", "Assumption 1"):
        assert needle in out


@pytest.mark.parametrize("content,suffix,needle", [
    ('{"row": [[1, 2], [3]], "col": [[1, 2], [3, 4]]}', ".json", "not rectangular"),
    ('{"row": [[1, "a"], [3, 4]], "col": [[1, 2], [3, 4]]}', ".json", "not a number"),
    ("1,2\n3,abc\n", ".csv", "not a number"),
    ("1,2\n3\n", ".csv", "not rectangular"),
    ('{"row": [[1, 2]', ".json", "invalid JSON"),
])
def test_bad_matrix_exits_2(tmp_path, capsys, content, suffix, needle):
    p = tmp_path / f"bad{suffix}"
    p.write_text(content)
    rc, out, err = run_cli(["--matrix", p], capsys)
    assert rc == 2
    assert needle in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err and out == ""


def test_bad_events_exit_2(tmp_path, capsys, events_file, mp_json):
    lonely = emp.write_events(tmp_path / "lonely.jsonl", [
        {"robot": 0, "index": 0, "method": "noise", "other": -1, "start_tick": 1,
         "active_end_tick": 5, "next_start_tick": 50, "c": 0.0, "ei": 0.1, "reward": -0.1}])
    garbled = tmp_path / "garbled.jsonl"
    garbled.write_text('{"robot": 1}\n')
    cases = [
        ([lonely], "no paired conflicts"),
        ([garbled], "missing field"),
        ([tmp_path / "absent.jsonl"], "cannot read"),
        ([], "nothing to analyse"),
        ([events_file, "--matrix", mp_json], "not both"),
        ([events_file, "--group-size", "3", "4"], "one value per events file"),
        ([events_file, "--beta", "1.5"], "beta"),
        ([events_file, "--gain-rate", "0"], "gain rate"),
        (["--matrix", mp_json, "--sweep-betas", "2"], "sweep-betas"),
        ([events_file, "--dt", "0"], "--dt"),
    ]
    for argv, needle in cases:
        rc, out, err = run_cli(FAST + argv, capsys)
        assert rc == 2, (argv, err)
        assert needle in err, (argv, err)
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_registers_as_subcommand(mp_json, capsys):
    """How the main `ei-forage` CLI uses this module."""
    parser = argparse.ArgumentParser(prog="ei-forage")
    sub = parser.add_subparsers(dest="command", required=True)
    game = sub.add_parser("game")
    game_cli.add_arguments(game)
    args = parser.parse_args(["game", "--matrix", str(mp_json), "--json", *FAST])
    assert game_cli.run(args) == 0
    assert json.loads(capsys.readouterr().out)["equilibria"]


def test_python_dash_m(mp_json, tmp_path):
    ok = subprocess.run([sys.executable, "-m", "ei_sim.cli.game", "--matrix",
                         str(mp_json), "--json", *FAST], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["equilibria"][0]["row"] == pytest.approx([0.5, 0.5])
    bad = tmp_path / "bad.json"
    bad.write_text('{"row": [[1, 2], [3]], "col": [[1, 2], [3, 4]]}')
    res = subprocess.run([sys.executable, "-m", "ei_sim.cli.game", "--matrix", str(bad)],
                         capture_output=True, text=True)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.startswith("ei-forage game: error:")


# ------------------------------------------------------------ bounded inputs (issue 14)


def _game_file(tmp_path, name, content: bytes):
    f = tmp_path / name
    f.write_bytes(content)
    return str(f)


@pytest.mark.parametrize("content, needle", [
    (b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),
    (json.dumps({"row": [[1e308, 0], [0, 1e308]], "col": [[1e308, 0], [0, 1e308]]}).encode(),
     "beyond +-1e+12"),
    (json.dumps({"row": np.eye(20).tolist(), "col": np.eye(20).tolist()}).encode(),
     "at most 8 strategies a side"),
    (bytes(range(256)) * 4, "binary"),
])
def test_hostile_matrices_are_one_line_errors(tmp_path, capsys, content, needle):
    code, out, err = run_cli(["--matrix", _game_file(tmp_path, "g.json", content)], capsys)
    assert code == 2 and err.count("\n") == 1 and needle in err, err


def test_hostile_events_files_are_one_line_errors(tmp_path, capsys):
    for content, needle in ((b"\xff\xfe" + b"x" * 100, "not UTF-8 text"),
                            (b'{"robot": 0' + b" " * 70_000 + b"}\n", "longer than 65536"),
                            (b"[" * 50_000 + b"\n", "nested too deeply")):
        code, out, err = run_cli([_game_file(tmp_path, "e.jsonl", content)], capsys)
        assert code == 2 and err.count("\n") == 1 and needle in err, err


@pytest.mark.parametrize("flags, needle", [
    (["--rounds", str(10 ** 12)], "rounds must be in [1, 1000000]"),
    (["--population", str(10 ** 9)], "population must be in [2, 100000]"),
    (["--rounds", "1000000", "--population", "100"], "population x rounds must be at most"),
    (["--rounds", "200000", "--sweep-seeds", "10"], "agent-rounds in all"),
    (["--sweep-seeds", "1000"], "--sweep-seeds must be in [1, 100]"),
])
def test_matching_runs_are_bounded_before_they_start(mp_json, capsys, flags, needle):
    code, out, err = run_cli(["--matrix", mp_json] + flags, capsys)
    assert code == 2 and needle in err, err
