"""Plugins: modules outside the project that add coordination methods or selectors.

Two ways in, both read before the first trial of a process:

* ``EI_FORAGING_PLUGINS``: a list of Python files or importable module names, separated
  by ``os.pathsep`` (``:``), imported in that order.  A child process (a robot
  container, a sweep's worker) inherits the variable, so every process of a run has the
  same methods.  One that cannot be imported is an error (:class:`PluginError`, one
  line): the user asked for it by name.
* an installed package's entry points in the groups ``ei_foraging.methods`` and
  ``ei_foraging.selectors`` (the object named is imported; its import registers).  A
  broken one is skipped with one warning line: another package's bug must not stop
  every run.

:func:`sources` names the files behind both without importing anything, so that
:mod:`ei_coordination.kernel_cache` can key the compiled kernels on them (a method is
compiled into the per-tick kernels).  This module imports nothing of the project.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import stat
import sys
from importlib import metadata
from pathlib import Path

__all__ = ["ENV", "GROUPS", "PluginError", "entries", "load_entry_points", "load_env", "sources"]

ENV = "EI_FORAGING_PLUGINS"
GROUPS = ("ei_foraging.methods", "ei_foraging.selectors")

_env_loaded = False


class PluginError(ValueError):
    """A plugin named in EI_FORAGING_PLUGINS cannot be found or imported (one line)."""


def entries() -> list[str]:
    """The plugins named in ``EI_FORAGING_PLUGINS``, in order."""
    return [e.strip() for e in os.environ.get(ENV, "").split(os.pathsep) if e.strip()]


def _is_file(entry: str) -> bool:
    return entry.endswith(".py") or os.sep in entry


def module_name(entry: str) -> str:
    """The name a plugin is imported as: a file's is derived from its contents' digest, so
    the same file under another path is the same module (and the same compiled code)."""
    if not _is_file(entry):
        return entry
    try:
        if not stat.S_ISREG(os.stat(entry).st_mode):  # a FIFO would block the read for ever
            raise PluginError(f"{ENV}: {entry} is not a regular file")
        digest = hashlib.sha256(Path(entry).read_bytes()).hexdigest()[:12]
    except OSError as e:
        raise PluginError(f"{ENV}: cannot read {entry}: {e.strerror}") from None
    return f"ei_foraging_plugin_{Path(entry).stem}_{digest}"


def _origin(module: str) -> Path | None:
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        return None
    if spec is None or spec.origin in (None, "built-in", "frozen"):
        return None
    return Path(spec.origin)


def sources() -> list[tuple[str, Path]]:
    """(name, file) of every plugin module, the environment's then the entry points',
    found without importing them; a package's ``__init__`` stands for its directory."""
    found = []
    for entry in entries():
        if _is_file(entry):
            found.append((Path(entry).stem, Path(entry)))
        else:
            origin = _origin(entry)
            if origin is not None:
                found.append((entry, origin))
    for group in GROUPS:
        for ep in sorted(metadata.entry_points(group=group), key=lambda e: e.name):
            origin = _origin(ep.module)
            if origin is not None:
                found.append((ep.module, origin))
    return found


def load_env() -> None:
    """Import the plugins of ``EI_FORAGING_PLUGINS`` once, in order."""
    global _env_loaded
    if _env_loaded:
        return
    _env_loaded = True
    for entry in entries():
        name = module_name(entry)
        if name in sys.modules:
            continue
        try:
            if _is_file(entry):
                spec = importlib.util.spec_from_file_location(name, entry)
                if spec is None or spec.loader is None:
                    raise PluginError(f"{ENV}: {entry} is not a Python file")
                module = importlib.util.module_from_spec(spec)
                sys.modules[name] = module
                try:
                    spec.loader.exec_module(module)
                except BaseException:
                    del sys.modules[name]
                    raise
            else:
                importlib.import_module(entry)
        except PluginError:
            raise
        except FileNotFoundError:
            raise PluginError(f"{ENV}: no such file: {entry}") from None
        except Exception as e:
            raise PluginError(f"{ENV}: plugin {entry} failed to load: "
                              f"{type(e).__name__}: {e}") from None


def load_entry_points(group: str, kind: str) -> None:
    """Import every entry point of ``group``; a broken one is skipped with one line."""
    for ep in sorted(metadata.entry_points(group=group), key=lambda e: e.name):
        try:
            ep.load()
        except Exception as e:  # another package's broken plugin: skipped, said once
            print(f"ei-foraging: warning: {kind} plugin {ep.name!r} ({ep.value}) not loaded: "
                  f"{type(e).__name__}: {e}", file=sys.stderr)
