"""ei_coordination.numba_startup: numba, imported through our packages, runs a kernel
without importing coverage or scipy.linalg (about half a CPU-second a process,
scripts/bench_startup.py --numba); a process that imported them first gives them to
numba as before, and both still import, and np.dot still compiles, afterwards.  A kernel
loaded from the cache does not load numba's typing and lowering registries; a kernel
compiled afterwards in the same process still gets them, and a trial's results are
those of numba's own eager load, bit for bit."""

from __future__ import annotations

import math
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
        "import colorsys  # the next import after both: the finder leaves\n"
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


# numba's registries: what Cache.load_overload's refresh imports, and no cached load needs
REGISTRIES = ("numba.np.arraymath", "numba.cpython.mathimpl", "numba.np.npdatetime")


def _registries_probe(extra: str = "") -> str:
    return ("import sys, ei_coordination\n"
            "from ei_coordination.geometry import wrap\n"
            "wrap(4.0)\n"
            f"print(*[m in sys.modules for m in {REGISTRIES!r}])\n" + extra)


def test_a_cached_kernel_loads_without_numbas_registries_and_a_new_one_still_compiles():
    _python(_registries_probe())  # the kernel in the cache (compiled here if it was not)
    out = _python(_registries_probe(
        "import math, numpy as np, numba\n"
        "f = numba.njit(lambda x: math.sin(x) + np.arange(3.0).sum())\n"  # not cached: compiled
        "print(round(f(0.5), 6), wrap(7), round(wrap(4.0), 6))\n"  # wrap(int): a new signature
        f"print(*[m in sys.modules for m in {REGISTRIES!r}])\n"))
    assert out[:3] == ["False"] * 3  # the cached load: no registries
    assert out[3] == "3.479426" and abs(float(out[4]) - (7 - 2 * math.pi)) < 1e-12
    assert out[5] == "-2.283185" and out[6:] == ["True"] * 3  # the compiles loaded them


def test_eager_refresh_is_numbas_own_load_and_a_trial_is_the_same_bit_for_bit(tmp_path):
    """EI_FORAGING_NUMBA_REFRESH=eager loads the registries as numba does; a 5-robot trial's
    JSON (every count and the events' digest) is the same either way."""
    import os

    _python(_registries_probe())
    eager = {**os.environ, "EI_FORAGING_NUMBA_REFRESH": "eager"}
    r = subprocess.run([sys.executable, "-c", _registries_probe()], capture_output=True,
                       text=True, timeout=300, env=eager)
    assert r.returncode == 0 and r.stdout.split() == ["True"] * 3, r.stderr
    sim = [sys.executable, "-m", "ei_sim.cli.main", "sim", "--robots", "5", "--duration", "300",
           "--seed", "4", "--json", "--no-progress"]
    runs = [subprocess.run(sim, capture_output=True, text=True, timeout=300, env=env)
            for env in (eager, None, None)]  # the second of ours loads from the cache
    assert all(r.returncode == 0 for r in runs), [r.stderr for r in runs]
    assert runs[0].stdout == runs[1].stdout == runs[2].stdout and '"events_digest"' in runs[0].stdout


def test_the_wrapper_replaces_only_the_load_overload_it_knows(monkeypatch):
    """A numba whose Cache.load_overload is another function (a later release) keeps it."""
    import types

    from ei_coordination import numba_startup

    class Cache:
        def load_overload(self, sig, target_context):
            return target_context.something_else(sig)

    fake = types.SimpleNamespace(Cache=Cache)
    assert numba_startup._loads_lazily(fake) is False
    assert Cache.load_overload is not numba_startup._load_overload

    class Known:
        def load_overload(self, sig, target_context):
            target_context.refresh()
            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context)

    known = types.SimpleNamespace(Cache=Known)
    monkeypatch.setenv(numba_startup.REFRESH_ENV, "eager")
    assert numba_startup._loads_lazily(known) is False
    monkeypatch.delenv(numba_startup.REFRESH_ENV)
    assert numba_startup._loads_lazily(known) is True
    assert Known.load_overload is numba_startup._load_overload
