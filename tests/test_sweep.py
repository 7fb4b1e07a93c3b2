"""Sweeps: determinism across executors, crash safety, --resume, the results table.

The determinism contract is checked end to end with the shipped ``quick`` preset: one
worker, two workers and a local Dask cluster must write the same rows (the file is in
completion order, so rows are compared sorted).  The crash test kills a running sweep
with SIGKILL and checks that every finished trial survived, that the workers went away
with their parent, and that ``--resume`` completes the table to exactly the rows of an
uninterrupted run.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from dataclasses import replace
from pathlib import Path

import pytest

from ei_coordination.config import TrialConfig, flatten
from ei_sim.cli import main as cli
from ei_sim.world.runner import run_trial
from ei_sim.experiments.spec import Point, SpecError, load_spec, parse_spec
from ei_sim.experiments.sweep import (
    RESULTS,
    ResultsWriter,
    cell,
    columns,
    make_row,
    read_table,
    run_one,
    run_sweep,
)

SMALL = """
name = "small"
robots = [3]
selectors = ["ei", "repel", "rnd", "noise"]
costs = ["none"]
trials = {trials}
duration_s = 40
checkpoints_s = [20, 40]
"""


def write_spec(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def sweep(*argv: str) -> int:
    return cli.main(["sweep", *argv, "--no-progress"])


def sorted_rows(d: Path) -> list[list[str]]:
    t = read_table(d / RESULTS)
    assert t.header is not None and t.torn_bytes == 0
    return [t.header] + sorted(t.rows)


# ------------------------------------------------------------------ rows


def test_a_row_is_every_config_field_and_every_sim_json_metric():
    spec = parse_spec(SMALL.format(trials=1).replace('["ei", "repel", "rnd", "noise"]', '["ei"]'),
                      source="s.toml")
    trial = spec.trials()[0]
    out = run_one(trial)
    header = columns(spec.base)
    row = dict(zip(header, out.row))
    assert len(out.row) == len(header)
    summary = run_trial(trial.cfg, trial.seed).summary
    for k, v in flatten(trial.cfg).items():
        assert row[k] == cell(v)
    assert row["seed"] == "0" and row["config_hash"] == spec.config_hash and row["cost"] == "none"
    for k in ("pucks_delivered", "conflicts", "dead_robots", "events_digest"):
        assert row[k] == str(getattr(summary, k))
    assert float(row["fuel_spent"]) == summary.fuel_spent
    assert {k: int(row[f"delivered_at_{k}"]) for k in ("20", "40")} == summary.delivered_at
    assert {m: int(row[f"method_uses_{m}"]) for m in summary.method_uses} == summary.method_uses
    assert out.key == trial.key


def test_cells_round_trip_floats_exactly():
    for x in (0.1, 1 / 3, 1e-12, 2.5e17, 1200.0):
        assert float(cell(x)) == x
    assert cell((600.0, 1200.0)) == "[600.0, 1200.0]" and cell(None) == ""


def test_make_row_refuses_a_summary_of_another_trial():
    cfg = TrialConfig(robots=3, selector="ei", duration_s=20.0, checkpoints_s=(20.0,))
    summary = run_trial(cfg, 0).summary
    with pytest.raises(RuntimeError, match="does not match"):
        make_row(cfg, 1, "h", summary)


def test_read_table_ignores_a_torn_last_line_and_reports_other_damage(tmp_path: Path):
    p = tmp_path / RESULTS
    with ResultsWriter(p, ["a", "b"], write_header=True) as w:
        w.append(["1", "2"])
        w.append(["3", "4"])
    with open(p, "a") as f:
        f.write("5,")  # what SIGKILL in the middle of a write would leave
    t = read_table(p)
    assert t.rows == [["1", "2"], ["3", "4"]] and t.torn_bytes == 2
    p.write_text("a,b\n1,2\n3\n4,5\n")
    with pytest.raises(SpecError, match="damaged at line 3"):
        read_table(p)


# ------------------------------------------------------------------ determinism (quick)


@pytest.fixture(scope="module")
def quick_runs(tmp_path_factory) -> dict[str, Path]:
    """The quick preset run three ways (about a minute on 2 cores in total)."""
    base = tmp_path_factory.mktemp("quick")
    runs = {"w1": ["--workers", "1", "--no-analyze"],
            "w2": ["--workers", "2"],  # this one also runs the analysis at the end
            "dask": ["--scheduler", "local", "--workers", "2", "--no-analyze"]}
    for name, extra in runs.items():
        assert sweep("quick", "--out", str(base / name), *extra) == 0, name
    return {name: base / name for name in runs}


def test_quick_rows_are_identical_whatever_the_workers_or_executor(quick_runs):
    ref = sorted_rows(quick_runs["w1"])
    assert len(ref) == 1 + len(load_spec("quick"))
    assert sorted_rows(quick_runs["w2"]) == ref
    assert sorted_rows(quick_runs["dask"]) == ref


def test_quick_sweep_ends_with_an_analysis(quick_runs):
    d = quick_runs["w2"]
    report = (d / "report.md").read_text()
    assert "ei-forage sweep quick --out" in report and "ei-forage analyze" in report
    for fig in ("fig2a_none.png", "fig2b_known.png", "fig2c_unknown.png"):
        assert (d / "figures" / fig).stat().st_size > 1000
    assert "| c1 |" in report and "| b1 |" in report and "| a1 |" in report
    assert (d / "spec.toml").read_text() == load_spec("quick").text


# ------------------------------------------------------------------ resume


def test_an_existing_table_needs_resume(tmp_path: Path, capsys):
    spec = write_spec(tmp_path, SMALL.format(trials=1))
    out = tmp_path / "out"
    assert sweep(str(spec), "--out", str(out), "--workers", "1", "--no-analyze") == 0
    before = (out / RESULTS).read_bytes()
    capsys.readouterr()
    assert sweep(str(spec), "--out", str(out), "--no-analyze") == 2
    assert "pass --resume" in capsys.readouterr().err
    # resuming a complete table runs nothing and changes nothing
    assert sweep(str(spec), "--out", str(out), "--resume", "--no-analyze") == 0
    assert "nothing to run" in capsys.readouterr().err
    assert (out / RESULTS).read_bytes() == before
    # more seeds: --resume runs only the new ones, to the rows of a fresh 2-seed sweep
    spec2 = write_spec(tmp_path, SMALL.format(trials=2), "s2.toml")
    assert sweep(str(spec2), "--out", str(out), "--resume", "--workers", "2", "--no-analyze") == 0
    assert (out / RESULTS).read_bytes().startswith(before)
    rows = read_table(out / RESULTS).rows
    assert len(rows) == 8 and len({tuple(r) for r in rows}) == 8


def test_resume_refuses_a_table_made_with_other_settings(tmp_path: Path, capsys):
    spec = write_spec(tmp_path, SMALL.format(trials=1).replace('"rnd", "noise"', '"rnd"'))
    out = tmp_path / "out"
    assert sweep(str(spec), "--out", str(out), "--workers", "1", "--no-analyze") == 0
    other = write_spec(tmp_path, SMALL.format(trials=1) + "[config.world]\nmoving_pucks = 10\n", "o.toml")
    before = (out / RESULTS).read_bytes()
    capsys.readouterr()
    assert sweep(str(other), "--out", str(out), "--resume", "--no-analyze") == 2
    assert "other settings" in capsys.readouterr().err
    assert (out / RESULTS).read_bytes() == before


def test_a_failing_trial_gets_no_row_and_is_retried_by_resume(tmp_path: Path):
    spec = parse_spec(SMALL.format(trials=1).replace('"rnd", "noise"', '"rnd"'), source="s.toml")
    # a point the spec checks would refuse (500 robots do not fit): it raises in the worker
    bad = replace(spec, points=spec.points + (Point("none", "repel", 500),))
    out = tmp_path / "out"
    res = run_sweep(bad, out, workers=2, progress=False, note=lambda m: None)
    assert res.ran == 3 and res.failed == 1
    assert "do not fit" in (out / "failures.log").read_text()
    assert len(read_table(out / RESULTS).rows) == 3
    again = run_sweep(bad, out, workers=1, resume=True, progress=False, note=lambda m: None)
    assert again.already_done == 3 and again.ran == 0 and again.failed == 1


# ------------------------------------------------------------------ SIGKILL


def _session_processes(sid: int) -> list[int]:
    pids = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            stat = Path(f"/proc/{d}/stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[3]) == sid and fields[0] != "Z":  # fields: state ppid pgrp session
            pids.append(int(d))
    return pids


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_sigkill_loses_no_finished_trial_and_resume_completes_it(tmp_path: Path):
    text = SMALL.format(trials=8)  # 32 short trials
    spec = write_spec(tmp_path, text)
    ref = tmp_path / "ref"
    assert sweep(str(spec), "--out", str(ref), "--workers", "2", "--no-analyze") == 0
    reference = sorted_rows(ref)

    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "ei_sim.cli.main", "sweep", str(spec), "--out", str(out),
           "--workers", "2", "--no-analyze", "--no-progress"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        table = out / RESULTS
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if table.exists() and table.read_bytes().count(b"\n") >= 4:  # header + 3 rows
                break
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        # the workers notice their parent is gone and exit by themselves
        deadline = time.monotonic() + 30
        while _session_processes(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _session_processes(proc.pid) == []
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        for pid in _session_processes(proc.pid):
            os.kill(pid, signal.SIGKILL)
        proc.stderr.close()

    killed = read_table(out / RESULTS)  # readable, at most a torn last line
    assert killed.header == reference[0]
    done = len(killed.rows)
    assert 3 <= done < 32, f"the sweep was killed too late to test anything ({done} rows)"
    strays = [r for r in killed.rows if r not in reference[1:]]
    assert not strays, (strays, reference)  # every surviving row is a finished trial

    # a torn last row as a kill mid-write leaves it; --resume must cut it off
    with open(out / RESULTS, "a") as f:
        f.write(",".join(reference[1][:7]))
    assert sweep(str(spec), "--out", str(out), "--resume", "--workers", "2", "--no-analyze") == 0
    assert sorted_rows(out) == reference
    runs = json.loads((out / "sweep.json").read_text())["runs"]
    assert len(runs) == 2 and runs[1]["to_run"] == 32 - done and runs[1]["ran"] == 32 - done
    assert "--resume" in runs[1]["command"]


def test_results_are_plain_csv(tmp_path: Path):
    """Any CSV reader can read the table (a tidy table is the interface to other tools)."""
    spec = write_spec(tmp_path, SMALL.format(trials=1).replace('"rnd", "noise"', '"rnd"'))
    out = tmp_path / "out"
    assert sweep(str(spec), "--out", str(out), "--workers", "1", "--no-analyze") == 0
    with open(out / RESULTS, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3 and {r["selector"] for r in rows} == {"ei", "repel", "rnd"}
    assert all(r["checkpoints_s"] == "[20.0, 40.0]" for r in rows)


def test_the_parents_thresholds_table_is_what_workers_use(tmp_path: Path):
    """A thresholds file rewritten after the spec was read (acim-train running
    meanwhile) must not change the sweep: the table loaded and hashed once is shipped."""
    from importlib import resources

    shipped = resources.files("ei_coordination").joinpath("data/acim_thresholds.json").read_text()
    th = tmp_path / "th.json"
    th.write_text(shipped)
    text = (SMALL.format(trials=1).replace('"ei", "repel", "rnd", "noise"', '"acim", "acim-nofuel"')
            + f"[config.acim]\nthresholds_file = '{th}'\n")
    spec = parse_spec(text, source="s.toml")
    th.write_text("not json")
    res = run_sweep(spec, tmp_path / "out", workers=2, progress=False, note=lambda m: None)
    assert res.ran == 2 and res.failed == 0
    assert {r[columns(spec.base).index("config_hash")] for r in read_table(tmp_path / "out" / RESULTS).rows} \
        == {spec.acim_hash}


def test_a_second_writer_of_a_sweep_folder_is_refused(tmp_path, capsys):
    """Issue 14: two `sweep --resume` on one folder at once both ran the same trials.  The
    folder is flocked while a sweep writes it: a second writer gets one line and exit 2
    and writes nothing; once the first is gone the folder is free again."""
    import fcntl

    spec = tmp_path / "s.toml"
    spec.write_text('robots = [2]\nselectors = ["noise"]\ncosts = ["none"]\ntrials = 1\n'
                    'duration_s = 2\ncheckpoints_s = [2]\n')
    out = tmp_path / "out"
    out.mkdir()
    fd = os.open(out, os.O_RDONLY)  # another writer holds the folder
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    try:
        status = cli.main(["sweep", str(spec), "--out", str(out), "--resume", "--no-progress",
                           "--no-analyze"])
        err = capsys.readouterr().err
        assert status == 2 and err.count("\n") == 1 and "being written by another sweep" in err
        assert list(out.iterdir()) == []
    finally:
        os.close(fd)
    status = cli.main(["sweep", str(spec), "--out", str(out), "--resume", "--no-progress",
                       "--no-analyze"])
    assert status == 0 and (out / "results.csv").read_text().count("\n") == 2
