"""The compiled switch over the registered methods, built from the registry without
generated source.

``advance_method(m, ...)`` and ``command_method(m, ...)`` are chains of small compiled
functions, one link a method in code order, each a closure over its method's function
and the next link::

    def link(m, r, p, ...):
        if m == code:
            return own(r, p, ...)
        return rest(m, r, p, ...)

Every link is ``inline="always"``: numba inlines the chain and every method's functions
into the per-tick kernels of :mod:`.core`, exactly as a hand-written ``if m == 0: ...
elif m == 1: ...`` (docs/benchmarks.md).  The chain is built when this module is
imported, which freezes the registry: the kernels are compiled over a fixed method set
(``kernel_cache`` keys their cache on every source and plugin).
"""

from __future__ import annotations

from numba import njit

from ei_coordination.methods import registry

__all__ = ["advance_method", "command_method"]


@njit(inline="always")
def _advance_none(m, r, p, x, y, th, fuel, seen, is_clear):
    return False


@njit(inline="always")
def _command_none(m, r, p, theta, target, task_v, task_w, u):
    return task_v, task_w, 0.0, 0


def _advance_link(code: int, own, rest):
    @njit(inline="always")
    def advance(m, r, p, x, y, th, fuel, seen, is_clear):
        if m == code:
            return own(r, p, x, y, th, fuel, seen, is_clear)
        return rest(m, r, p, x, y, th, fuel, seen, is_clear)
    return advance


def _command_link(code: int, own, rest):
    @njit(inline="always")
    def command(m, r, p, theta, target, task_v, task_w, u):
        if m == code:
            return own(r, p, theta, target, task_v, task_w, u)
        return rest(m, r, p, theta, target, task_v, task_w, u)
    return command


def _build():
    specs = registry.specs()
    registry.freeze()
    advance, command = _advance_none, _command_none
    for spec in reversed(specs):  # the first method is the outermost test
        code = int(spec.method)
        advance = _advance_link(code, spec.advance, advance)
        command = _command_link(code, spec.command, command)
    return advance, command


advance_method, command_method = _build()
