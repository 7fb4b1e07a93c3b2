"""The selectors by name: one :class:`SelectorSpec` per selector, registered by the module
that defines it.

A selector is one module (in this package, a plugin named in ``EI_FORAGING_PLUGINS``,
any module imported before the trial, or an installed package's entry point in the group ``ei_foraging.selectors``) that
calls :func:`register` with its name, factory, label and needs.  Every table of
selectors (the config's valid names, the figures' labels and order, which selectors
read a thresholds file) derives from here.  This module imports only
:mod:`ei_coordination.plugins` (and, when it first loads, the methods' registry), so the
config can validate names against it.
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass
from typing import Any, Callable

from ei_coordination import plugins

__all__ = ["SelectorSpec", "explain", "families", "get", "load_needs", "names", "register",
           "register_family", "specs"]

ENTRY_POINT_GROUP = "ei_foraging.selectors"


@dataclass(frozen=True)
class SelectorSpec:
    """What the rest of the project needs to know about one selector.

    ``factory(cfg, needs)`` makes one robot's selector (``needs``: what ``load`` returned,
    else None); ``label`` names it in figures and reports, ``order`` places it in their
    tables (lower first); ``fuel_in_ei`` says whether the EI cost C of its events counts
    fuel (False for ``ei-nofuel``); ``load(cfg)`` reads what the selector needs before a
    trial starts (ACIM's thresholds table), once per process, raising ConfigError with a
    one-line message when it cannot; ``digest(needs)`` names that data in a sweep's
    config hash, so that a changed table is a different experiment.  ``tracks``: the
    robot keeps the aligned EI's tracker of the robot it meets (``aligned``), and each
    closed event carries its estimate; ``oracle``: the selector reads the simulator's
    timelines of the whole team (analysis only: headless runs, never the ROS graph).
    """

    name: str
    factory: Callable[[Any, Any], Any]
    label: str
    order: int = 100
    fuel_in_ei: bool = True
    load: Callable[[Any], Any] | None = None
    digest: Callable[[Any], str] | None = None
    tracks: bool = False
    oracle: bool = False


_SPECS: dict[str, SelectorSpec] = {}
#: parametric selectors, ``PREFIX:ARGUMENT`` (``mix:repel=0.9,noise=0.1``): the prefix's
#: ``make(name, argument)`` returns the spec, or raises ValueError with a one-line reason
_FAMILIES: dict[str, Callable[[str, str], SelectorSpec]] = {}
_loaded = False


def register_family(prefix: str, make: Callable[[str, str], SelectorSpec]) -> None:
    """Add a parametric selector: every name ``prefix:ARGUMENT`` is ``make(name, ARGUMENT)``."""
    _FAMILIES[prefix] = make


def _from_family(name: str) -> tuple[SelectorSpec | None, str | None]:
    prefix, sep, arg = name.partition(":") if isinstance(name, str) else ("", "", "")
    make = _FAMILIES.get(prefix) if sep else None
    if make is None:
        return None, None
    try:
        return make(name, arg), None
    except ValueError as e:
        return None, str(e)


def register(spec: SelectorSpec) -> SelectorSpec:
    """Add ``spec``; a name registered twice with another factory is an error."""
    old = _SPECS.get(spec.name)
    if old is not None and old.factory is not spec.factory:
        raise ValueError(f"selector {spec.name!r} is registered twice")
    _SPECS[spec.name] = spec
    return spec


def _load_builtin() -> None:
    """The methods first (a fixed selector per method), then every module of this
    package and the selector plugins, once."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    from ei_coordination.methods import registry as methods

    methods.load()  # the built-in methods and EI_FORAGING_PLUGINS
    package = __name__.rpartition(".")[0]
    for info in pkgutil.iter_modules(importlib.import_module(package).__path__):
        if not info.name.startswith("_") and info.name != "registry":
            importlib.import_module(f"{package}.{info.name}")
    plugins.load_entry_points(ENTRY_POINT_GROUP, "selector")


def specs() -> list[SelectorSpec]:
    """Every selector, in table order."""
    _load_builtin()
    return sorted(_SPECS.values(), key=lambda s: (s.order, s.name))


def names() -> tuple[str, ...]:
    return tuple(s.name for s in specs())


def get(name: str) -> SelectorSpec | None:
    """The selector called ``name`` (a registered one, or a parametric one such as
    ``mix:repel=0.9,noise=0.1``), or None."""
    _load_builtin()
    spec = _SPECS.get(name) if isinstance(name, str) else None
    return spec if spec is not None else _from_family(name)[0]


def explain(name: str) -> str | None:
    """Why a parametric selector's name is not valid (None when it is, or is no
    parametric name at all)."""
    _load_builtin()
    return _from_family(name)[1]


def families() -> tuple[str, ...]:
    """The parametric selectors' prefixes."""
    _load_builtin()
    return tuple(sorted(_FAMILIES))


def load_needs(cfg) -> Any:
    """What ``cfg.selector`` needs loaded before the trial (None when nothing)."""
    spec = get(cfg.selector)
    return None if spec is None or spec.load is None else spec.load(cfg)
