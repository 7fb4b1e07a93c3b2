"""numba's start-up without two libraries our kernels never use.

Two of numba's modules import, while they are imported themselves, a library for a
feature we do not use:

* ``numba.misc.coverage_support`` runs ``import coverage``, so that a coverage run can be
  told which lines of a kernel were compiled.  In our venv coverage is installed
  (colcon-core, in the ``test`` extra, requires pytest-cov).
* ``numba.np.arraymath`` (loaded with the first kernel) runs ``import
  scipy.linalg.cython_blas`` to learn whether ``np.convolve`` and ``np.correlate`` may
  call BLAS for their inner products.  No kernel of ours calls either (nor any BLAS
  function); ``np.dot``, ``@`` and ``np.linalg`` in a kernel still work, since numba
  imports scipy again when it compiles them.

Together they cost every process that runs a kernel 0.3-0.4 of its 1.3-1.9 CPU-s of
numba start-up (``scripts/bench_startup.py --numba``, docs/benchmarks.md): every
``ei-forage sim``, launcher, robot container and sweep worker, a few hundred processes in
``make test``.

:func:`install` puts a finder on ``sys.meta_path`` that refuses those imports to those two
modules only, while each is being executed, and only where the library is not imported
yet (under ``coverage run`` coverage is, and numba gets it as before; a process that
imported scipy.linalg keeps BLAS for np.convolve).  Every other importer, another thread
importing scipy meanwhile included, is untouched; the finder removes itself once both
modules have loaded.
"""

from __future__ import annotations

import sys

#: numba's module -> the imports refused to it while it is executed
REFUSED = {
    "numba.misc.coverage_support": ("coverage",),
    "numba.np.arraymath": ("scipy", "scipy.linalg", "scipy.linalg.cython_blas"),
}


def _initializing(module) -> bool:
    return bool(getattr(getattr(module, "__spec__", None), "_initializing", False))


def _running(importer: str) -> bool:
    """Whether this thread's stack holds ``importer``'s module code (the import comes
    from it, or from a function it called); another thread's import is never refused."""
    frame = sys._getframe(2)
    while frame is not None:
        if frame.f_code.co_name == "<module>" and frame.f_globals.get("__name__") == importer:
            return True
        frame = frame.f_back
    return False


class _Refuser:
    """A meta-path finder that finds nothing: it only refuses :data:`REFUSED`'s imports
    to the module that makes them, while it runs."""

    def find_spec(self, name, path=None, target=None):
        loaded = 0
        for importer, names in REFUSED.items():
            module = sys.modules.get(importer)
            if module is None:
                continue
            if not _initializing(module):
                loaded += 1
            elif name in names and _running(importer):
                raise ModuleNotFoundError(f"{name} is not imported for {importer} "
                                          "(ei_coordination.numba_startup)", name=name)
        if loaded == len(REFUSED):
            uninstall()  # numba is up: nothing left to refuse
        return None


_FINDER = _Refuser()


def install() -> None:
    """Refuse :data:`REFUSED`'s imports to numba (a no-op once numba's first kernel has
    loaded)."""
    if all(m in sys.modules for m in REFUSED) or _FINDER in sys.meta_path:
        return
    sys.meta_path.insert(0, _FINDER)


def uninstall() -> None:
    try:
        sys.meta_path.remove(_FINDER)
    except ValueError:
        pass
