"""The last inputs that hung or crashed the command line, and its outputs' OS errors: a
FIFO, a directory, a device or a socket given where a file is read is one line and exit 2
before anything opens it (a FIFO hung ``sim --config`` and ``game`` on today's main);
numbers beyond a parser's limits are one line and exit 2 (a traceback from ``--set``);
an output that fails (a full device, a file-size limit mid-write) is one line and a
non-zero exit, and leaves no half-written file under its name (``--events /dev/full``
was a traceback; a write cut short left a partial file)."""

from __future__ import annotations

import os
import resource
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from ei_sim.output import OutputError, open_output, write_text

CLI = [sys.executable, "-m", "ei_sim.cli.main"]
NINES = "9" * 5000


def _run(*argv: str, cwd: Path | None = None, fsize: int | None = None,
         timeout: float = 60) -> subprocess.CompletedProcess:
    def limit() -> None:  # writes beyond ``fsize`` bytes fail with EFBIG
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    return subprocess.run(CLI + list(argv), capture_output=True, text=True, timeout=timeout,
                          cwd=cwd, preexec_fn=limit if fsize is not None else None)


def _one_line(r: subprocess.CompletedProcess, code: int, *words: str) -> None:
    assert r.returncode == code, (r.returncode, r.stderr[-2000:])
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr[-2000:]
    for w in words:
        assert w in r.stderr, r.stderr


@pytest.fixture
def specials(tmp_path):
    """A FIFO, a directory, a device and a listening Unix socket, each named like a file."""
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    folder = tmp_path / "dir.toml"
    folder.mkdir()
    sock_path = tmp_path / "sock.toml"
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(sock_path))
    s.listen()
    try:
        yield {"a FIFO": fifo, "a directory": folder, "a device": Path("/dev/zero"),
               "a socket": sock_path}
    finally:
        s.close()


# the commands that read a file, with the file's place in their arguments
READERS = {
    "config": lambda p: ["sim", "--duration", "1", "--config", str(p)],
    "spec": lambda p: ["sweep", str(p), "--dry-run"],
    "thresholds": lambda p: ["sim", "--duration", "1", "--selector", "acim", "--set",
                             f"acim.thresholds_file={p}"],
    "game file": lambda p: ["game", "--matrix", str(p)],
    "events": lambda p: ["game", str(p)],
    "game file, with --out": lambda p: ["game", "--matrix", str(p), "--out", "g"],
    "bag": lambda p: ["report", str(p)],
}


@pytest.mark.parametrize("reader", sorted(READERS))
def test_a_file_that_is_not_regular_is_refused_before_it_is_opened(reader, specials, tmp_path):
    for kind, path in specials.items():
        if reader == "bag" and kind == "a directory":
            continue  # a bag's folder is looked into for its one .mcap file (its own line)
        r = _run(*READERS[reader](path), cwd=tmp_path, timeout=30)
        assert r.returncode == 2, (reader, kind, r.stderr)
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, (reader, kind, r.stderr)
        assert any(w in r.stderr for w in ("regular file", "directory", "not a file")), \
            (reader, kind, r.stderr)
    assert not (tmp_path / "g").exists()


@pytest.mark.parametrize("argv", [
    ["--set", f"learning.rho={NINES}"], ["--set", f"robots={NINES}"],
    ["--set", f"learning.rho=-{NINES}"]])
def test_numbers_beyond_the_parsers_limits_are_one_line(argv):
    _one_line(_run("sim", "--duration", "1", *argv), 2)


@pytest.mark.parametrize("name, text", [
    ("big.toml", f"[learning]\nrho = {NINES}\n"), ("big.yaml", f"learning:\n  rho: {NINES}\n"),
    ("big.json", f'{{"learning": {{"rho": {NINES}}}}}')])
def test_numbers_beyond_the_parsers_limits_in_a_config_file_are_one_line(tmp_path, name, text):
    (tmp_path / name).write_text(text)
    _one_line(_run("sim", "--duration", "1", "--config", str(tmp_path / name)), 2, "malformed")


def test_a_full_device_for_the_events_is_one_line_exit_1():
    _one_line(_run("sim", "--world", "direct", "--robots", "8", "--duration", "10", "--events", "/dev/full"), 1,
              "No space left on device")


def test_a_write_cut_short_leaves_no_events_file_and_keeps_the_old_one(tmp_path):
    """The file-size limit stops the write half-way (EFBIG): one line, exit 1, the events
    file as it was before the run, no temporary left beside it."""
    out = tmp_path / "events.jsonl"
    r = _run("sim", "--duration", "60", "--robots", "10", "--events", str(out), fsize=4000)
    _one_line(r, 1, "cannot write events file")
    assert not out.exists() and list(tmp_path.iterdir()) == []
    out.write_text("the previous run\n")
    _run("sim", "--duration", "60", "--robots", "10", "--events", str(out), fsize=4000)
    assert out.read_text() == "the previous run\n" and list(tmp_path.iterdir()) == [out]
    r = _run("sim", "--duration", "60", "--robots", "10", "--events", str(out))
    assert r.returncode == 0 and out.read_text().count("\n") > 10


def test_game_plots_into_a_folder_it_cannot_write_are_one_line(tmp_path, events_file):
    """A plot cut short by the file-size limit: one line, exit 1, and every picture in the
    folder whole (no partial PNG under a plot's name, no temporary file left)."""
    r = _run("game", str(events_file), "--out", "/dev/full/plots")
    assert r.returncode != 0 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    out = tmp_path / "g"
    _one_line(_run("game", str(events_file), "--out", str(out), fsize=30000), 1,
              "cannot write plot")
    for p in out.iterdir():
        assert not p.name.startswith("."), p
        assert p.read_bytes().endswith(b"IEND\xaeB`\x82"), f"{p} is not a whole PNG"


@pytest.fixture(scope="module")
def events_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("ev") / "events.jsonl"
    # the direct world's 180 deg detector logs conflicts from both robots: a complete game
    r = _run("sim", "--robots", "10", "--selector", "ei", "--duration", "300", "--world", "direct",
             "--events", str(out))
    assert r.returncode == 0, r.stderr
    return out


# ------------------------------------------------------------------ ei_sim.output


def test_open_output_renames_only_a_complete_file(tmp_path):
    p = tmp_path / "x.txt"
    with pytest.raises(RuntimeError):
        with open_output(p, "x") as f:
            f.write("half")
            raise RuntimeError("stopped")
    assert list(tmp_path.iterdir()) == []
    write_text(p, "whole\n", "x")
    assert p.read_text() == "whole\n" and list(tmp_path.iterdir()) == [p]
    assert p.stat().st_mode & 0o044  # the usual mode, not the temporary file's 0600


def test_open_output_refuses_a_directory_and_writes_a_device_in_place(tmp_path):
    with pytest.raises(OutputError, match="is a directory"):
        write_text(tmp_path, "x", "x")
    write_text("/dev/null", "x", "x")  # no rename over a device
    assert Path("/dev/null").is_char_device()
    with pytest.raises(OutputError, match="No space left"):
        write_text("/dev/full", "x" * 100000, "x")


# ------------------------------------------------------------------ game's bound


def test_an_events_file_over_the_bound_is_refused_at_once(tmp_path):
    """32 MiB, what ``game`` finishes in under 10 s (docs/game.md; 1 GiB on today's main,
    which read this file and analysed it); also several files together."""
    from ei_sim.experiments.game.empirical import MAX_EVENTS_BYTES

    assert MAX_EVENTS_BYTES == 32 << 20
    big = tmp_path / "big.jsonl"
    with open(big, "wb") as f:
        f.truncate(MAX_EVENTS_BYTES + 1)  # sparse: costs no disk
    r = _run("game", str(big), timeout=20)
    _one_line(r, 2, "larger than 32 MiB")
    halves = []
    for k in range(2):
        halves.append(tmp_path / f"half{k}.jsonl")
        with open(halves[-1], "wb") as f:
            f.truncate(MAX_EVENTS_BYTES // 2 + 1)
    _one_line(_run("game", *map(str, halves), timeout=20), 2, "together")


def test_a_plugin_that_is_not_a_regular_file_is_one_line(tmp_path):
    """EI_FORAGING_PLUGINS naming a FIFO hung every command at import (the kernel
    cache's digest read it)."""
    fifo = tmp_path / "plugin.py"
    os.mkfifo(fifo)
    r = subprocess.run(CLI + ["sim", "--duration", "1"], capture_output=True, text=True,
                       timeout=30, env=dict(os.environ, EI_FORAGING_PLUGINS=str(fifo)))
    _one_line(r, 2, "not a regular file")


def test_a_full_device_for_the_bag_is_one_line(ros_domain):
    """``--record`` writes the bag under its own name by design (docs/reliability.md); an
    OS error is one line and a non-zero exit (it ended in ``...: None``)."""
    pytest.importorskip("rclpy")
    r = _run("launch", "--robots", "3", "--duration", "20", "--record", "/dev/full", timeout=120)
    assert r.returncode != 0 and "Traceback" not in r.stderr, r.stderr
    errors = [line for line in r.stderr.splitlines() if "error" in line]
    assert errors == ["ei-forage: error: composed recorder: cannot write bag: No space left "
                      "on device"], r.stderr
    # written in place: the device is still a device, and nothing was left beside it
    import stat

    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
    assert not os.path.lexists("/dev/full.partial.mcap")
