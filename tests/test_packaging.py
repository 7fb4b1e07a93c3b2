"""The install is quiet: setuptools builds the project without a warning, every data
file ships in the wheel, and ``make`` prints one line a step (issue 24, item 3)."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = {  # a data file of each data directory, as it must appear in the wheel
    "ei_sim/presets/fig2a.toml", "ei_sim/presets/quick.toml", "ei_sim/live/web/index.html",
    "ei_sim/live/web/view.js", "ei_ros/fastdds_hosts.xml",
    "ei_coordination/data/acim_thresholds.json",
}


def test_wheel_builds_without_setuptools_warnings(tmp_path):
    # the build as pip runs it for `make demo` (isolated build environment)
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", str(tmp_path),
                        str(ROOT)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    out = r.stdout + r.stderr
    for needle in ("Package would be ignored", "BuildBackendWarning", "SetuptoolsDeprecationWarning",
                   "is absent from the `packages` configuration", "deprecated"):
        assert needle not in out, out[out.find(needle) - 400:out.find(needle) + 400]
    wheel = next(tmp_path.glob("ei_foraging-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    assert DATA <= names, DATA - names


def test_make_prints_one_line_a_step():
    # the recipe, not a run: `make -n` shows each step's echo and its output redirected
    r = subprocess.run(["make", "-n", "-B", ".venv/.installed"], cwd=ROOT, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    echoes = [ln for ln in lines if ln.startswith("echo ")]
    assert len(echoes) == 4 and all("[" in e for e in echoes)  # venv, pip, install, kernels
    pips = [ln for ln in lines if "pip install" in ln]
    assert pips and all(">>.venv/install.log 2>&1" in ln for ln in pips)
