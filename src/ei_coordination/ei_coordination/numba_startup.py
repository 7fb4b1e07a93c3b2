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

A third cost is not an import of a library but numba's own registries.  Before it loads a
kernel from its on-disk cache, numba's ``Cache.load_overload`` calls
``target_context.refresh()``, which imports some forty of numba's modules (every typing
declaration and lowering implementation it has: ``numba.np.arraymath``, ``npdatetime``,
``npyfuncs``, ``mathimpl``, ...) and registers them, about 0.4 CPU-s.  Machine code read
back from the cache needs none of them: they type and lower a function being *compiled*.
What it does need of that refresh, numba's runtime (``rtsys.initialize``: the allocator a
kernel's arrays use), it still gets.  So once ``numba.core.caching`` has executed,
:func:`install`'s finder wraps ``Cache.load_overload`` to initialize the runtime and load,
without the refresh.  A kernel that is not in the cache is compiled as before, and
numba's compiler refreshes the contexts itself before it types anything
(``numba.core.compiler``); so does the target context when it lacks an implementation.
The wrapper is applied only where ``load_overload`` is the function it replaces (its
names checked), and ``EI_FORAGING_NUMBA_REFRESH=eager`` (docs/choices.md) keeps
numba's own, the way back should a plugin's kernel need it.
"""

from __future__ import annotations

import os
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


#: numba's module whose ``Cache.load_overload`` loads cached kernels without the refresh
CACHING = "numba.core.caching"
#: ``Cache.load_overload``'s names in numba 0.68 (the function the wrapper replaces)
_LOAD_OVERLOAD_NAMES = ("refresh", "_guard_against_spurious_io_errors", "_load_overload")
#: ``EI_FORAGING_NUMBA_REFRESH=eager``: numba's own load_overload, its refresh included
REFRESH_ENV = "EI_FORAGING_NUMBA_REFRESH"


def _load_overload(self, sig, target_context):
    """numba's ``Cache.load_overload`` without its ``target_context.refresh()``: the
    runtime a loaded kernel's arrays need is initialized, the registries are not loaded
    (numba's compiler loads them before it compiles anything)."""
    from numba.core.runtime import rtsys

    rtsys.initialize(target_context)
    with self._guard_against_spurious_io_errors():
        return self._load_overload(sig, target_context)


def _loads_lazily(caching) -> bool:
    """Wrap ``caching.Cache.load_overload`` (True), unless it is not the function this
    module knows or the user asked for numba's own (False)."""
    cache = getattr(caching, "Cache", None)
    original = getattr(cache, "load_overload", None)
    if original is _load_overload:
        return True
    names = getattr(getattr(original, "__code__", None), "co_names", ())
    if os.environ.get(REFRESH_ENV, "") == "eager" or names != _LOAD_OVERLOAD_NAMES:
        return False
    cache.load_overload = _load_overload
    return True


class _ThenWrap:
    """The loader of ``numba.core.caching``, which wraps ``load_overload`` once the module
    has executed and then hands the module its own loader back."""

    def __init__(self, loader):
        self.loader = loader

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module):
        try:
            self.loader.exec_module(module)
        finally:
            module.__loader__ = module.__spec__.loader = self.loader
        _loads_lazily(module)


class _Finder:
    """A meta-path finder that finds nothing of its own: it refuses :data:`REFUSED`'s
    imports to the module that makes them, while it runs, and hands ``numba.core.caching``
    to :class:`_ThenWrap`."""

    def find_spec(self, name, path=None, target=None):
        if name == CACHING:
            return self._caching_spec(name, path, target)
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
        if loaded == len(REFUSED) and CACHING in sys.modules:
            uninstall()  # numba is up: nothing left to refuse or wrap
        return None

    def _caching_spec(self, name, path, target):
        """numba.core.caching's spec from the finders after this one, its loader wrapped."""
        finders = sys.meta_path[sys.meta_path.index(self) + 1:] if self in sys.meta_path else []
        for finder in finders:
            find = getattr(finder, "find_spec", None)
            spec = find(name, path, target) if find is not None else None
            if spec is not None:
                if spec.loader is not None and hasattr(spec.loader, "exec_module"):
                    spec.loader = _ThenWrap(spec.loader)
                return spec
        return None


_FINDER = _Finder()


def install() -> None:
    """Refuse :data:`REFUSED`'s imports to numba and load cached kernels without numba's
    registries (a no-op once numba's first kernel has loaded)."""
    if CACHING in sys.modules:
        _loads_lazily(sys.modules[CACHING])
    numba_up = all(m in sys.modules for m in REFUSED) and CACHING in sys.modules
    if numba_up or _FINDER in sys.meta_path:
        return
    sys.meta_path.insert(0, _FINDER)


def uninstall() -> None:
    try:
        sys.meta_path.remove(_FINDER)
    except ValueError:
        pass
