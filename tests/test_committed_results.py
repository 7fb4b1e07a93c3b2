"""The committed results still come out of the code: a spread of committed sweep rows
(TeamBots and solver worlds, every cost scenario, ACIM among them) re-run to the same
CSV text (``scripts/check_results.py``; its full run is quoted in docs/benchmarks.md)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_a_sample_of_committed_rows_reproduces_byte_for_byte():
    dirs = ["docs/results/direct/fig2a", "docs/results/direct/fig2b", "docs/results/direct/fig2c",
            "docs/results/solver/fig2a"]
    out = subprocess.run([sys.executable, "scripts/check_results.py", "--sample", "3", *dirs],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    lines = [line for line in out.stdout.splitlines() if "rows re-run" in line]
    assert len(lines) == 4 and all("3 rows re-run, 3 identical, 0 different" in line for line in lines)


def test_the_checker_sees_a_changed_row(tmp_path):
    """The check can fail: a committed row with one delivery more is reported."""
    import csv

    src = ROOT / "docs" / "results" / "direct" / "fig2c" / "results.csv"
    rows = list(csv.reader(src.open()))
    header, first = rows[0], rows[1]
    first[header.index("pucks_delivered")] = str(int(first[header.index("pucks_delivered")]) + 1)
    d = tmp_path / "tampered"
    d.mkdir()
    with (d / "results.csv").open("w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows([header, first])
    out = subprocess.run([sys.executable, "scripts/check_results.py", "--all", str(d)], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 1 and "1 different" in out.stdout and "pucks_delivered" in out.stdout
