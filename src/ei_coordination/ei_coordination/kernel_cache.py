"""Where numba keeps the compiled kernels, keyed on the project's sources.

Numba's on-disk cache (``@njit(cache=True)``) is invalidated per source file: a kernel
that calls a compiled function from another module (the headless loop calls
``controller.perceive_one``, which inlines ``fsm.task_one``, ...) keeps its old machine
code when only that other module changes, and numba then runs the old logic without a
word.  So the cache directory is named by a digest of every module of the three
packages, in every subpackage (the walk is recursive, so moving a module into a
subpackage cannot hide it from the key): any edit of any of them starts a fresh cache
(the kernels compile once, a few seconds), and the directories of other digests are
removed once they are an hour old.

The cache lives in the user's cache folder (``$XDG_CACHE_HOME/ei-foraging/numba``, by
default ``~/.cache/ei-foraging/numba``), never inside the installed package: a
site-packages may be read-only, and importing a library should not write into it.

Hashing every module's bytes and asking every installed package for plugin entry points
takes tens of milliseconds, at every import.  So the digest is kept: a small file in the
cache folder, ``key-<stat key>.json``, named by a digest of what is cheap to read (each
module's path, size and modification time, the sys.path directories' modification times,
which change when a package is installed or removed, and ``EI_FORAGING_PLUGINS``), holds
the digest and the plugin files it covered (their sizes and times are checked too).  Any
change of those is a new stat key and the full digest once more; the same bytes under a
new time only cost that recomputation (:func:`cached_digest`).

Called once from ``ei_coordination/__init__.py``, before any kernel is decorated.  It
sets ``NUMBA_CACHE_DIR`` in the environment (numba re-reads its configuration from the
environment when it compiles) and, to tell it from one the user set (left alone),
``EI_FORAGING_NUMBA_CACHE_DIR``; a child process that inherits both computes its own key
(its plugins may differ from its parent's).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import shutil
import sys
import time
from pathlib import Path

PACKAGES = ("ei_msgs_py", "ei_coordination", "ei_sim")
_OURS = "EI_FORAGING_NUMBA_CACHE_DIR"  # the NUMBA_CACHE_DIR that configure() set, if it did
PLUGINS_ENV = "EI_FORAGING_PLUGINS"  # plugins.ENV (that module is not imported here)
KEEP_OLD_S = 3600.0  # caches of other digests younger than this are left in place


def package_dirs() -> list[Path]:
    """The directories of the project's packages that are installed (without importing them)."""
    dirs = []
    for name in PACKAGES:
        if name == __package__:
            dirs.append(Path(__file__).parent)
            continue
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.submodule_search_locations:
            dirs.extend(Path(p) for p in spec.submodule_search_locations)
    return dirs


def plugin_files() -> list[tuple[str, Path]]:
    """(name, file) of every plugin (``ei_coordination.plugins``), found without importing
    it: a method of a plugin is compiled into the kernels as the built-in ones are."""
    spec = importlib.util.spec_from_file_location(
        "_ei_plugins_probe", Path(__file__).with_name("plugins.py"))
    probe = importlib.util.module_from_spec(spec)  # the package is mid-import: load the file
    spec.loader.exec_module(probe)
    return probe.sources()


def _sources(dirs: list[Path]):
    """(label, path) of every ``*.py`` file under ``dirs``, in the digest's order."""
    for d in dirs:
        paths = (p for p in d.rglob("*.py") if "__pycache__" not in p.parts)
        for path in sorted(paths, key=lambda p: p.relative_to(d).as_posix()):
            yield f"{d.name}/{path.relative_to(d).as_posix()}", path


def _plugin_sources(plugins: list[tuple[str, Path]]):
    """(label, path) of every file of the plugins, in the digest's order."""
    for name, path in plugins:
        files = (sorted(p for p in path.parent.rglob("*.py") if "__pycache__" not in p.parts)
                 if path.name == "__init__.py" else [path])
        for f in files:
            yield f"plugin:{name}/{f.name}", f


def _stat(path: Path | str) -> list:
    try:
        st = os.stat(path)
    except OSError:
        return [str(path), -1, -1]
    return [str(path), st.st_size, st.st_mtime_ns]


def stat_key(dirs: list[Path]) -> str:
    """A digest of what is cheap to read: each module's path, size and modification
    time, the modification time of each sys.path directory (installing or removing a
    package changes it: entry points may come or go) and ``EI_FORAGING_PLUGINS``."""
    h = hashlib.sha256()
    for label, path in _sources(dirs):
        h.update(json.dumps([label, *_stat(path)[1:]]).encode())
    for entry in sys.path:
        if entry and os.path.isabs(entry) and os.path.isdir(entry):
            h.update(json.dumps(_stat(entry)).encode())
    h.update(os.environ.get(PLUGINS_ENV, "").encode())
    return h.hexdigest()[:16]


def cached_digest(root: Path, dirs: list[Path]) -> str:
    """``source_digest(dirs, plugin_files())``, read from ``root/key-<stat key>.json``
    when that file exists and the plugin files it names are as they were; else computed
    and written there (atomically: concurrent processes write the same bytes)."""
    key = root / f"key-{stat_key(dirs)}.json"
    try:
        record = json.loads(key.read_text())
        if all(_stat(path) == [path, size, mtime] for path, size, mtime in record["plugins"]):
            return str(record["digest"])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    plugins = plugin_files()
    digest = source_digest(dirs, plugins)
    record = {"digest": digest, "plugins": [_stat(f) for _, f in _plugin_sources(plugins)]}
    try:
        tmp = key.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(record))
        os.replace(tmp, key)
    except OSError:  # a read-only cache folder: the digest is still right
        pass
    return digest


def source_digest(dirs: list[Path], plugins: list[tuple[str, Path]] = ()) -> str:
    """sha256 over the relative paths and bytes of every ``*.py`` file under ``dirs``,
    subpackages included (sorted; ``__pycache__`` is not source), then over each plugin's
    name and bytes (a plugin package: its whole directory)."""
    h = hashlib.sha256()
    for label, path in _sources(dirs):
        h.update(label.encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    for label, f in _plugin_sources(plugins):
        h.update(label.encode())
        try:
            # not a regular file (a FIFO would block here): loading it will say so
            h.update(f.read_bytes() if f.is_file() else b"?")
        except OSError:  # unreadable: loading it will say so
            h.update(b"?")
        h.update(b"\0")
    return h.hexdigest()[:16]


def cache_root() -> Path:
    """``$XDG_CACHE_HOME/ei-foraging/numba`` (``~/.cache/...`` when it is unset)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ei-foraging" / "numba"


def configure() -> Path | None:
    """Point numba's cache at ``cache_root()/<digest>``; returns it (None when the user
    chose ``NUMBA_CACHE_DIR`` or the directory cannot be made)."""
    inherited = os.environ.get("NUMBA_CACHE_DIR")
    if inherited and inherited != os.environ.get(_OURS):
        return None  # the user's choice
    # else unset, or set by this function in a parent process (a child of a run inherits
    # the variable, but its plugins may differ: it keys its own cache)
    root = cache_root()
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError:  # a read-only install: numba falls back to its own locations
        return None
    target = root / cached_digest(root, package_dirs())
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    now = time.time()
    for old in root.iterdir():  # other digests and keys; spare recent ones a process may still use
        try:
            if old != target and now - old.stat().st_mtime > KEEP_OLD_S:
                shutil.rmtree(old, ignore_errors=True) if old.is_dir() else old.unlink()
        except OSError:
            pass
    os.environ["NUMBA_CACHE_DIR"] = os.environ[_OURS] = str(target)
    if "numba" in sys.modules:  # imported before us: make it re-read the environment
        from numba.core import config

        config.reload_config()
    return target
