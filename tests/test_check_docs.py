"""scripts/check_docs.py (issue 32): every command block of README.md and docs/*.md is
marked runnable or skipped with a reason, and the runnable ones run (exit 0) on a short
duration."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from support.helpers import load_script

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "check_docs.py"


@pytest.fixture(scope="module")
def check_docs():
    return load_script("check_docs")


def test_every_command_block_is_marked_and_every_skip_says_why(check_docs):
    blocks = check_docs.all_blocks()
    assert [b.source for b in blocks if not b.mode] == []
    assert [b.source for b in blocks if b.mode == "skip" and not b.reason] == []
    runnable = [b for b in blocks if b.mode.startswith("run")]
    assert len(runnable) >= 15 and all(b.commands for b in runnable)
    # the README's command table is checked too, its long examples skipped with a reason
    table = [b for b in blocks if "command table" in b.source]
    assert any("ei-forage sim " in b.lines[0] for b in table if b.mode == "run")
    assert all(b.reason for b in table if b.mode == "skip")


def test_a_block_with_no_marker_is_a_problem(check_docs, tmp_path, monkeypatch):
    page = tmp_path / "docs" / "page.md"
    page.parent.mkdir()
    page.write_text("Text.\n\n```sh\nei-forage sim --robots 3\n```\n\n"
                    "<!-- check-docs: run -->\n```sh\n$ ei-forage sim --robots 3 \\\n"
                    "    --seed 1\noutput line\n```\n")
    monkeypatch.setattr(check_docs, "ROOT", tmp_path)
    a, b = check_docs.blocks_of(page)
    assert a.mode == "" and b.mode == "run"
    assert b.commands == ["ei-forage sim --robots 3 --seed 1"]  # the transcript's command only


def test_durations_are_shortened_unless_run_as_written(check_docs):
    s = check_docs.shorten
    assert s("ei-forage sim --robots 5 --duration 1200 --json", 10) == "ei-forage sim --robots 5 --duration 10 --json"
    assert s("ei-forage launch --robots 5   # a note", 10) == "ei-forage launch --robots 5 --duration 10  # a note"
    assert s("ei-forage sim --duration 5", 10) == "ei-forage sim --duration 5"
    assert s("ei-forage report run.mcap", 10) == "ei-forage report run.mcap"


def _pages():
    """The pages to run, one test each: those that start ROS 2 in the serial ROS tier, the
    others in the parallel tier (about half of the whole check's 77 s)."""
    return [pytest.param(page, marks=[pytest.mark.ros] if ros else [], id=page)
            for page, ros in load_script("check_docs").runnable_pages().items()]


def test_pages_that_start_ros_are_told_apart(check_docs):
    pages = check_docs.runnable_pages()
    assert pages["docs/ros.md"] and pages["docs/replay.md"] and pages["README.md"]
    assert not pages["docs/configuration.md"] and not pages["docs/game.md"]
    assert check_docs._starts_ros("ei-forage replay run.mcap --rate 2")
    assert not check_docs._starts_ros("ei-forage report run.mcap --out run_report")


@pytest.mark.slow
@pytest.mark.parametrize("page", _pages())
def test_the_documented_commands_run(page, request):
    """Every runnable block of the page, in order, in a scratch folder of the page's own."""
    if request.node.get_closest_marker("ros"):
        request.getfixturevalue("ros_domain")  # its own ROS domain, /dev/shm cleaned after
    r = subprocess.run([sys.executable, str(SCRIPT), "--short", "5", "--only", f"{page}:"],
                       capture_output=True, text=True, timeout=1500)
    assert r.returncode == 0, (r.stdout[-3000:], r.stderr[-3000:])
    assert "check_docs: ok" in r.stdout and not r.stdout.startswith("check_docs: 0 blocks")
