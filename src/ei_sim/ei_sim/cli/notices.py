"""One-line notices of what a command does while it seems idle.

:class:`CompileNotice` listens to numba's ``numba:compile`` events, which numba fires only
when a kernel is really compiled (not when it is loaded from the on-disk cache,
:mod:`ei_coordination.kernel_cache`): the first compile says so on stderr, and when the
command ends one more line gives the time compiling took.  A run whose kernels are all
cached prints nothing.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["CompileNotice"]


class CompileNotice:
    """A context manager: while it is open, the compiles it sees are announced once and
    timed (nested compiles, a kernel compiling its callees, count once)."""

    def __init__(self, stream: TextIO | None = None):
        self.stream = stream
        self.kernels = 0
        self.seconds = 0.0
        self._depth = 0
        self._t0 = 0.0
        self._listener = None

    def _out(self, text: str) -> None:
        print(f"ei-forage: {text}", file=self.stream or sys.stderr, flush=True)

    def on_start(self, event) -> None:
        if self._depth == 0:
            if self.kernels == 0:
                self._out("compiling the numba kernels (once after an install or an edit; "
                          "cached for the next runs) ...")
            self._t0 = time.perf_counter()
        self._depth += 1
        self.kernels += 1

    def on_end(self, event) -> None:
        self._depth -= 1
        if self._depth == 0:
            self.seconds += time.perf_counter() - self._t0

    def __enter__(self) -> "CompileNotice":
        try:
            from numba.core import event as ev
        except ImportError:  # no numba, nothing compiles
            return self
        notice = self

        class _Listener(ev.Listener):
            def on_start(self, event):
                notice.on_start(event)

            def on_end(self, event):
                notice.on_end(event)

        self._listener = _Listener()
        ev.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc) -> None:
        if self._listener is not None:
            from numba.core import event as ev

            ev.unregister("numba:compile", self._listener)
            self._listener = None
        if self.kernels:
            self._out(f"kernels compiled in {self.seconds:.1f} s ({self.kernels} functions)")
