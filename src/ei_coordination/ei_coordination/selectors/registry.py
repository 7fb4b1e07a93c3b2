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

__all__ = ["SelectorSpec", "get", "load_needs", "names", "register", "specs"]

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
    config hash, so that a changed table is a different experiment.
    """

    name: str
    factory: Callable[[Any, Any], Any]
    label: str
    order: int = 100
    fuel_in_ei: bool = True
    load: Callable[[Any], Any] | None = None
    digest: Callable[[Any], str] | None = None


_SPECS: dict[str, SelectorSpec] = {}
_loaded = False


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
    """The selector called ``name``, or None."""
    _load_builtin()
    return _SPECS.get(name)


def load_needs(cfg) -> Any:
    """What ``cfg.selector`` needs loaded before the trial (None when nothing)."""
    spec = get(cfg.selector)
    return None if spec is None or spec.load is None else spec.load(cfg)
