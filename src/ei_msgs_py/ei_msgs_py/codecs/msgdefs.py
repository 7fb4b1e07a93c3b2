"""Full ``ros2msg`` message definitions, built the way rosbag2 builds MCAP schemas.

Why this exists: an MCAP bag is only self-describing (Foxglove, ``mcap_ros2`` decoders,
``ros2 bag info``) if every schema carries the *complete* definition of its type: the
type's own ``.msg`` text followed by the text of every type it uses, recursively.
rosbag2's MCAP plugin (``rosbag2_storage_mcap``, ``message_definition_cache.cpp``)
defines that format; this module reproduces it byte for byte by reading the installed
``.msg`` files, so that writing and reporting bags needs no ROS runtime (no rclpy).

The format, as rosbag2 writes it:

* the root type's ``.msg`` file, verbatim (comments and blank lines kept);
* then, for each dependency not seen before, depth first, in the *sorted* order of
  the dependency names of the type that uses it (rosbag2 keeps them in a
  ``std::set``): a newline, a line of 80 ``=``, a line ``MSG: <name>`` and that
  type's full text (which recursively includes its own new dependencies).

``<name>`` is the type as written in the field (``std_msgs/Header``), or
``<package>/<Type>`` for an unqualified name (``Pose`` inside geometry_msgs becomes
``geometry_msgs/Pose``).  Two deliberate, documented extensions, which never change the
output for the standard message packages: an unqualified ``Header`` means
``std_msgs/Header`` (as in ROS 1 and rosidl), and ``wstring``, ``time`` and
``duration`` are builtins (``mcap_ros2``'s parser treats them so; rosbag2 would fail to
find a ``.msg`` for them and fall back to IDL).
"""

from __future__ import annotations

import functools
import json
import os
import re
import sys
from pathlib import Path

__all__ = [
    "DEFINITION_SEPARATOR",
    "MessageDefinitionNotFound",
    "clear_cache",
    "dependencies",
    "find_msg_file",
    "message_definition",
    "type_hash",
]

DEFINITION_SEPARATOR = "=" * 80
"""The separator line rosbag2 puts before each dependency's ``MSG:`` line."""

# The field-type pattern of rosbag2's MSG_FIELD_TYPE_REGEX: a type token at the start of
# a line, an optional array suffix ``[]``, ``[N]``, ``[<=N]``, then whitespace.  Bounded
# strings (``string<=N``) do not match it, which is right: they are builtins.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")

# ``pkg/Type`` or ``pkg/msg/Type`` (rosbag2's PACKAGE_TYPENAME_REGEX, msg namespace only).
_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:msg/)?([a-zA-Z][a-zA-Z0-9_]*)$")

_BUILTINS = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring", "time", "duration",
})

_MAX_DEPTH = 50  # rosbag2's MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH


class MessageDefinitionNotFound(LookupError):
    """No installed ``.msg`` file for a type; the message names where we looked."""


def _split_type_name(type_name: str) -> tuple[str, str]:
    """``geometry_msgs/msg/Pose`` or ``geometry_msgs/Pose`` -> (package, Type)."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise ValueError(f"not a ROS 2 message type name: {type_name!r}; "
                         "expected 'package/msg/Type' or 'package/Type'")
    return match.group(1), match.group(2)


def _share_dirs(package: str) -> list[Path]:
    """Candidate ``share/<package>`` directories, most authoritative first.

    The ament index (``AMENT_PREFIX_PATH``, as in a sourced ROS install or a colcon
    workspace) comes first; then the interpreter's own prefix, where the ROS 2 wheels
    of a plain venv install their ``share/`` tree without setting any environment.
    """
    dirs: list[Path] = []
    if os.environ.get("AMENT_PREFIX_PATH"):
        try:
            from ament_index_python.packages import (
                PackageNotFoundError,
                get_package_share_directory,
            )
        except ImportError:
            pass
        else:
            try:
                dirs.append(Path(get_package_share_directory(package)))
            except PackageNotFoundError:
                pass
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix)):
        dirs.append(Path(prefix) / "share" / package)
    return dirs


@functools.lru_cache(maxsize=None)
def find_msg_file(type_name: str) -> Path:
    """Path of the installed ``.msg`` file of ``type_name`` (cached)."""
    package, name = _split_type_name(type_name)
    candidates = [d / "msg" / f"{name}.msg" for d in _share_dirs(package)]
    for path in candidates:
        if path.is_file():
            return path
    raise MessageDefinitionNotFound(
        f"no .msg file for {type_name!r}; looked in "
        + ", ".join(str(p) for p in candidates))


@functools.lru_cache(maxsize=None)
def _msg_text(type_name: str) -> str:
    """The ``.msg`` file's text, verbatim (rosbag2 strips nothing)."""
    with open(find_msg_file(type_name), encoding="utf-8", newline="") as f:
        return f.read()


def _resolve(token: str, package: str) -> str | None:
    """Dependency name for a field-type token, or None for a builtin."""
    if token in _BUILTINS:
        return None
    if "/" in token:
        return token
    if token == "Header":
        return "std_msgs/Header"
    return f"{package}/{token}"


@functools.lru_cache(maxsize=None)
def dependencies(type_name: str) -> tuple[str, ...]:
    """Direct non-builtin field types of ``type_name``, sorted as rosbag2 sorts them."""
    package, _ = _split_type_name(type_name)
    deps = {_resolve(m.group(1), package) for m in _FIELD_TYPE.finditer(_msg_text(type_name))}
    deps.discard(None)
    return tuple(sorted(deps))  # type: ignore[arg-type]


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """Complete ``ros2msg`` definition of ``type_name`` as rosbag2 writes it (cached).

    >>> text = message_definition("geometry_msgs/msg/PoseArray")
    >>> "MSG: std_msgs/Header" in text
    True
    """
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(f"definition of {type_name!r} nests deeper than "
                                 f"{_MAX_DEPTH} levels")
        parts = [_msg_text(name)]
        for dep in dependencies(name):
            if dep not in seen:
                seen.add(dep)
                parts.append(f"\n{DEFINITION_SEPARATOR}\nMSG: {dep}\n")
                parts.append(append(dep, depth - 1))
        return "".join(parts)

    return append(type_name, _MAX_DEPTH)


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str | None:
    """The ``RIHS01_...`` type-description hash rosidl generated for ``type_name``.

    rosbag2 stores it as the channel's ``topic_type_hash``; rosidl installs it beside
    the ``.msg`` file in ``<Type>.json``.  None when that file is absent.
    """
    package, name = _split_type_name(type_name)
    full_name = f"{package}/msg/{name}"
    for share in _share_dirs(package):
        path = share / "msg" / f"{name}.json"
        if not path.is_file():
            continue
        with open(path, encoding="utf-8") as f:
            description = json.load(f)
        for entry in description.get("type_hashes", ()):
            if entry.get("type_name") == full_name:
                return str(entry["hash_string"])
    return None


def clear_cache() -> None:
    """Forget every cached lookup (for tests, or after installing message packages)."""
    for cached in (find_msg_file, _msg_text, dependencies, message_definition, type_hash):
        cached.cache_clear()
