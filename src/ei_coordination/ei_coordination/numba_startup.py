"""numba's start-up without the coverage library it does not need.

``numba.misc.coverage_support`` runs ``import coverage`` when numba is imported, so that a
coverage run can be told which lines of a kernel were compiled.  In our venv coverage is
installed (colcon-core, in the ``test`` extra, requires pytest-cov), and importing it
costs every process that imports numba about 0.1 CPU-s (docs/benchmarks.md, "numba
without coverage"): every ``ei-forage sim``, robot container and launcher, a few hundred
processes in ``make test``.

:func:`install` puts a finder on ``sys.meta_path`` that refuses ``coverage`` to that one
module, while it is being executed, and only when coverage is not imported yet (under
``coverage run`` or pytest-cov it is, and numba gets it as before).  Every other importer
of coverage is untouched; the finder removes itself once numba's module has loaded.
"""

from __future__ import annotations

import sys

_SUPPORT = "numba.misc.coverage_support"


class _NoCoverageForNumba:
    """A meta-path finder that consults nothing: it only refuses ``coverage`` to
    numba's coverage support while that module runs."""

    def find_spec(self, name, path=None, target=None):
        support = sys.modules.get(_SUPPORT)
        initializing = getattr(getattr(support, "__spec__", None), "_initializing", False)
        if support is not None and not initializing:
            uninstall()  # numba is up: nothing left to refuse
        elif name == "coverage" and initializing:
            raise ModuleNotFoundError("hidden from numba's coverage support", name=name)
        return None


_FINDER = _NoCoverageForNumba()


def install() -> None:
    """Refuse coverage to numba's coverage support (no-op when numba or coverage is
    already imported)."""
    if _SUPPORT in sys.modules or "coverage" in sys.modules or _FINDER in sys.meta_path:
        return
    sys.meta_path.insert(0, _FINDER)


def uninstall() -> None:
    try:
        sys.meta_path.remove(_FINDER)
    except ValueError:
        pass
