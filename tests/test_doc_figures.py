"""The committed figures the docs say a command makes are what scripts/make_doc_figures.py
makes now (issue 32, item 4): re-made into a scratch folder, byte for byte the committed."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from support.helpers import load_script

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_scaling_and_density_are_remade_from_the_committed_runs(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "make_doc_figures.py"),
                        "--only", "scaling,density", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    for name in ("scaling.png", "density.png"):
        assert (tmp_path / name).read_bytes() == (ROOT / "docs" / "figures" / name).read_bytes(), \
            f"docs/figures/{name} is stale: run scripts/make_doc_figures.py"


def test_the_scaling_figure_is_drawn_from_the_readmes_table():
    mdf = load_script("make_doc_figures", "mdf")
    rows = mdf.scale_rows((ROOT / "README.md").read_text())
    assert [r["robots"] for r in rows] == [39, 100, 300, 1000, 3000, 10000]
    assert rows[-1]["ms"] == pytest.approx(59.421)
    cmds = mdf.report_commands((ROOT / "docs" / "replay.md").read_text())
    assert cmds[0].startswith("ei-forage launch --robots 10") and "--record run.mcap" in cmds[0]
    assert cmds[1] == "ei-forage report run.mcap --out run_report --snapshots 60"
