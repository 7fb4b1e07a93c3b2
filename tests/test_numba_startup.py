"""ei_coordination.numba_startup: numba, imported through our packages, starts without the
coverage library (about 0.1 CPU-s a process, scripts/bench_startup.py --coverage), and a
process that imported coverage first, or imports it later, gets it as before."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytest.importorskip("coverage")  # in the test venv through colcon-core's pytest-cov


def _python(code: str) -> str:
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def test_numba_through_our_package_does_not_import_coverage_and_coverage_still_imports():
    out = _python(
        "import sys, ei_sim.world.runner, numba.misc.coverage_support as c, "
        "ei_coordination.numba_startup as s\n"
        "print('coverage' in sys.modules, c.coverage_available, s._FINDER in sys.meta_path)\n"
        "import coverage\n"
        "print(coverage.Coverage is not None)")
    assert out.splitlines() == ["False False False", "True"]


def test_a_process_that_imported_coverage_first_gives_it_to_numba():
    out = _python("import coverage, ei_coordination, numba.misc.coverage_support as c\n"
                  "print(c.coverage_available)")
    assert out == "True"
