"""``acim-train``'s report and the thresholds file's world (issue 24, item 10): a table
per group size (the method chosen, its CCC, every method's deliveries), the thresholds
and how to use the file; the file records the world it was trained in, and a trial of
another world that loads it warns once on stderr (one line)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from ei_sim.cli.main import main


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("acim") / "t.json"
    cap = pytest.MonkeyPatch()
    import io
    import sys

    buf = io.StringIO()
    cap.setattr(sys, "stdout", buf)
    try:
        rc = main(["acim-train", "--sizes", "3,5", "--trials", "1", "--duration", "30",
                   "--out", str(out), "--no-progress", "--workers", "1"])
    finally:
        cap.undo()
    assert rc == 0
    return out, buf.getvalue()


def test_the_report_has_a_row_per_size_and_says_how_to_use_the_file(trained):
    out, text = trained
    doc = json.loads(out.read_text())
    assert doc["provenance"]["world"] == "teambots"
    for key in ("fuel_aware", "fuel_unaware"):
        block = text.split(f"{key}: cost ")[1]
        for best in doc["provenance"]["variants"][key]["best"]:
            row = re.search(rf"^\s+{best['robots']}\s+{best['method']}\s+([\d.]+)\s", block, re.M)
            assert row, (key, best, block)
            assert float(row.group(1)) == pytest.approx(best["operating_ccc"], abs=5e-4)
        assert "thresholds (CCC bands): " in block
    assert f"use it: ei-forage sim --selector acim --set acim.thresholds_file={out}" in text
    assert "trained in the 'teambots' world" in text


def _sim(capsys, path: Path) -> str:
    rc = main(["sim", "--robots", "3", "--selector", "acim", "--duration", "5",
               "--set", f"acim.thresholds_file={path}"])
    assert rc == 0
    return capsys.readouterr().err


def test_a_file_of_another_world_warns_once(trained, tmp_path, capsys):
    out, _ = trained
    assert "warning" not in _sim(capsys, out)  # trained in this world: silent
    doc = json.loads(out.read_text())
    doc["provenance"]["world"] = "direct"
    other = tmp_path / "direct.json"
    other.write_text(json.dumps(doc))
    err = _sim(capsys, other)
    lines = [line for line in err.splitlines() if "warning" in line]
    assert len(lines) == 1 and "trained in the 'direct' world" in lines[0]
    assert "runs in 'teambots'" in lines[0]
    del doc["provenance"]["world"]  # a file from before the record: nothing to compare
    old = tmp_path / "old.json"
    old.write_text(json.dumps(doc))
    assert "warning" not in _sim(capsys, old)
