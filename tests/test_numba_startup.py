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


def test_only_the_importers_own_imports_are_refused_not_another_threads(tmp_path, monkeypatch):
    """The finder's rule on stand-in modules: while ``importer`` runs, its own import of a
    refused name fails, and another thread importing a refused name meanwhile gets it."""
    import threading

    from ei_coordination import numba_startup

    (tmp_path / "sync_ns.py").write_text("import threading\nstarted = threading.Event()\n"
                                         "done = threading.Event()\n")
    (tmp_path / "lib_a.py").write_text("")
    (tmp_path / "lib_b.py").write_text("")
    (tmp_path / "importer_ns.py").write_text(
        "import sync_ns\nsync_ns.started.set()\nsync_ns.done.wait(30)\n"
        "try:\n    import lib_b\n    refused = False\nexcept ImportError:\n    refused = True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(numba_startup, "REFUSED", {"importer_ns": ("lib_a", "lib_b")})
    got = {}

    def other_thread():
        import sync_ns

        sync_ns.started.wait(30)
        try:
            import lib_a  # noqa: F401
            got["a"] = True
        except ImportError:
            got["a"] = False
        sync_ns.done.set()

    numba_startup.install()
    try:
        t = threading.Thread(target=other_thread)
        t.start()
        import importer_ns
        t.join(30)
    finally:
        numba_startup.uninstall()
        for m in ("sync_ns", "lib_a", "lib_b", "importer_ns"):
            sys.modules.pop(m, None)
    assert got == {"a": True} and importer_ns.refused is True
