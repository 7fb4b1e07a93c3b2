"""The coordination methods by name: one :class:`MethodSpec` per method, registered by
the module that defines it.

A method is one module (:mod:`.noise`, :mod:`.aggression`, :mod:`.repel` here; a plugin
anywhere, see :mod:`ei_coordination.plugins`) that calls :func:`register` with

* its **label** (the config value of its fixed selector, its name in event files and
  plots) and two colours (plots, arena markers);
* ``begin(st, i, pose, offset, robot, draw)``: Python, when robot ``i`` starts it: set
  its own memory fields, drawing numbers with ``draw()`` (the robot's stream);
* ``advance(r, p, x, y, th, fuel, seen, is_clear) -> bool``: compiled
  (``@njit(inline="always")``), once a tick while it runs: has it completed? ``r`` is
  the robot's memory record, ``p`` the :class:`~.core.MethodParams` record, ``seen``
  the signal shown by the robot it is in conflict with (0 when out of view),
  ``is_clear`` whether no collision has been pending for ``clear_ticks`` ticks;
* ``command(r, p, theta, target, task_v, task_w, u) -> (v, w, signal, used)``:
  compiled, its command while it runs (``u``: the next number of the robot's stream,
  ``used``: 1 if it consumed it, else 0);
* ``rate``: its nominal fuel burn per second (a number: the default of the config key
  ``cost.<label>_rate``, :class:`~ei_coordination.config.CostConfig`);
* ``fields``: the memory fields it adds to the robot's record (numpy dtype fields; a
  name two methods declare alike is shared).

Everything else derives from the registry: ``Method`` (its code, label, colours), the
fixed selectors, the learners' action set (every registered method), the fuel rates,
the robot's memory record, the codecs' range check, the plots, and the compiled
dispatch (:mod:`.dispatch`).  The common part of every method (the timeout, running out
of fuel, the active interval's end) is :mod:`.core`'s.

Methods are fixed once the kernels are built (the dispatch is compiled code): a method
registered after that is refused; load plugins through ``EI_FORAGING_PLUGINS``.
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass
from typing import Any, Callable

from ei_msgs_py.records import Method

from ei_coordination import plugins

__all__ = ["MethodSpec", "fields", "get", "load", "register", "specs"]

ENTRY_POINT_GROUP = "ei_foraging.methods"
_BUILTIN = ("noise", "aggression", "repel")  # codes 0, 1, 2, before any plugin


@dataclass(frozen=True)
class MethodSpec:
    method: Method
    advance: Callable
    command: Callable
    begin: Callable[..., None]
    rate: float
    fields: tuple = ()

    @property
    def label(self) -> str:
        return self.method.label


_SPECS: dict[int, MethodSpec] = {}
_loaded = False
_frozen = False


def register(label: str, *, advance: Callable, command: Callable,
             begin: Callable[..., None] | None = None, rate: float = 0.0,
             fields: list | tuple = (), color: str | None = None,
             rgba: tuple[float, float, float, float] | None = None) -> Method:
    """Add the method ``label``; returns its :class:`Method` (its code is the next free;
    the paper's three have theirs, and their colours, in ``records``)."""
    if _frozen:
        raise RuntimeError(f"method {label!r} registered after the kernels were built; "
                           f"load it with {plugins.ENV}")
    for fn, what in ((advance, "advance"), (command, "command")):
        if not hasattr(fn, "py_func"):
            raise TypeError(f"method {label!r}: {what} must be a numba @njit function")
    if isinstance(rate, bool) or not isinstance(rate, (int, float)):
        raise TypeError(f"method {label!r}: rate must be a number (units per second), "
                        f"not {type(rate).__name__}")
    if label == "motion":
        raise ValueError("a method cannot be called 'motion' (cost.motion_rate is the driving rate)")
    method = Method.register(label, color, rgba)
    old = _SPECS.get(int(method))
    if old is not None and old.advance is not advance:
        raise ValueError(f"method {label!r} is registered twice")
    _SPECS[int(method)] = MethodSpec(method, advance, command, begin or _begin_nothing, float(rate),
                                     tuple(fields))
    return method


def _begin_nothing(st, i, pose, offset, robot, draw) -> None:
    pass


def load() -> None:
    """The built-in methods, then the plugins (``EI_FORAGING_PLUGINS``, entry points), once."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    package = __name__.rpartition(".")[0]
    for name in _BUILTIN:
        importlib.import_module(f"{package}.{name}")
    for info in pkgutil.iter_modules(importlib.import_module(package).__path__):
        if info.name not in _BUILTIN and info.name not in ("core", "dispatch", "registry"):
            importlib.import_module(f"{package}.{info.name}")
    plugins.load_env()
    plugins.load_entry_points(ENTRY_POINT_GROUP, "method")


def specs() -> list[MethodSpec]:
    """Every method, in code order."""
    load()
    missing = [m.label for m in Method if int(m) not in _SPECS]
    if missing:  # a Method made without register(): it has no behaviour
        raise RuntimeError(f"method(s) {', '.join(missing)} have no registered behaviour")
    return [_SPECS[k] for k in sorted(_SPECS)]


def get(method: Method | int) -> MethodSpec:
    load()
    return _SPECS[int(method)]


def fields() -> list:
    """The memory fields every method adds, each once, in code order."""
    out: dict[str, tuple] = {}
    for spec in specs():
        for f in spec.fields:
            if f[0] in out and out[f[0]] != tuple(f):
                raise ValueError(f"method {spec.label!r}: memory field {f[0]!r} clashes "
                                 f"with another method's")
            out.setdefault(f[0], tuple(f))
    return list(out.values())


def freeze() -> None:
    """No method may be added any more (the dispatch is being compiled)."""
    global _frozen
    _frozen = True
