"""Bad input gets one clear line on stderr and exit status 2, never a traceback."""

import subprocess
import sys

import pytest


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "ei_sim.cli.main", *args], capture_output=True,
                          text=True, timeout=120, cwd=cwd)


def assert_bad_input(out, needle):
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "Traceback" not in out.stderr and needle in lines[0]


@pytest.mark.parametrize("args, needle", [
    (["--selector", "bogus"], "unknown selector"),
    (["--robots", "0"], "robots must be >= 1"),
    (["--robots", "200"], "do not fit"),
    (["--duration", "-5"], "duration"),
    (["--cost", "free"], "unknown cost scenario"),
    (["--set", "learning.rho=0"], "learning.rho"),
    (["--set", "learning.rho=1.5"], "learning.rho"),
    (["--set", "learning.beta=-0.1"], "learning.beta"),
    (["--set", "world.nonsense=3"], "unknown key"),
    (["--robots", "three"], "invalid int"),
    (["--config", "/nonexistent/cfg.toml"], "cannot read config"),
])
def test_bad_sim_input(args, needle):
    assert_bad_input(cli("sim", "--duration", "1", *args), needle)


def test_malformed_and_unknown_key_config_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[world\narena_size = 5\n")
    assert_bad_input(cli("sim", "--config", str(bad)), "malformed config")
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[world]\narena_sise = 5.0\n")
    assert_bad_input(cli("sim", "--config", str(unknown)), "unknown key 'arena_sise'")
    wrong_type = tmp_path / "type.yaml"
    wrong_type.write_text("world:\n  arena_size: big\n")
    assert_bad_input(cli("sim", "--config", str(wrong_type)), "expected float")
    section = tmp_path / "section.toml"
    section.write_text("[wrld]\narena_size = 5.0\n")
    assert_bad_input(cli("sim", "--config", str(section)), "unknown section")


def test_a_good_config_file_is_applied(tmp_path):
    import json

    good = tmp_path / "good.toml"
    good.write_text("robots = 4\nselector = 'noise'\nduration_s = 20.0\n[world]\nhome_radius = 0.7\n")
    out = cli("sim", "--config", str(good), "--json")
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    assert (s["robots"], s["selector"], s["duration_s"]) == (4, "noise", 20.0)


def test_unknown_subcommand_and_flag():
    assert_bad_input(cli("fly"), "invalid choice")
    assert_bad_input(cli("sim", "--wings", "2"), "unrecognized arguments")


def test_unwritable_events_file():
    assert_bad_input(cli("sim", "--duration", "1", "--events", "/nonexistent/dir/e.jsonl"),
                     "cannot write events file")


@pytest.mark.parametrize("name", sorted(__import__("ei_sim.cli.main", fromlist=["SUBCOMMANDS"]).SUBCOMMANDS))
def test_every_subcommand_builds_its_parser(name, capsys):
    """Each registered subcommand's module loads and its parser builds (``--help`` exits 0)."""
    from ei_sim.cli.main import main as cli_main

    with pytest.raises(SystemExit) as e:
        cli_main([name, "--help"])
    assert e.value.code == 0
    assert capsys.readouterr().out.startswith("usage: ei-forage " + name)
