"""ei_coordination.numba_startup: numba, imported through our packages, runs a kernel
without importing coverage or scipy.linalg (about half a CPU-second a process,
scripts/bench_startup.py --numba); a process that imported them first gives them to
numba as before, and both still import, and np.dot still compiles, afterwards."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytest.importorskip("coverage")  # in the test venv through colcon-core's pytest-cov


def _python(code: str) -> list[str]:
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return r.stdout.split()


def test_a_kernel_through_our_package_imports_neither_and_both_still_import_after():
    out = _python(
        "import sys, ei_coordination.numba_startup as s\n"
        "from ei_coordination.geometry import wrap\n"
        "import numba.misc.coverage_support as c, numba.np.arraymath as am\n"
        "print(round(wrap(4.0), 6), 'coverage' in sys.modules, 'scipy.linalg' in sys.modules,\n"
        "      c.coverage_available, am._HAVE_BLAS, s._FINDER in sys.meta_path)\n"
        "import coverage, scipy.linalg, numpy as np, numba\n"
        "dot = numba.njit(lambda a, b: np.dot(a, b))\n"
        "print(coverage.Coverage.__name__, dot(np.ones(3), np.arange(3.0)))")
    assert out == ["-2.283185", "False", "False", "False", "False", "False", "Coverage", "3.0"]


def test_a_process_that_imported_them_first_gives_them_to_numba():
    out = _python("import coverage, scipy.linalg.cython_blas, ei_coordination\n"
                  "from ei_coordination.geometry import wrap\n"
                  "wrap(4.0)\n"
                  "import numba.misc.coverage_support as c, numba.np.arraymath as am\n"
                  "print(c.coverage_available, am._HAVE_BLAS)")
    assert out == ["True", "True"]
