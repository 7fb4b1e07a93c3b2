"""What the robot package reads from files and users, checked: the one error every bad
input becomes (:class:`ConfigError`, one line for the user), and the bounded readers of
config, spec and thresholds files (no FIFO hang, no megabyte quoted, no duplicate key).

The bottom of the package: it imports nothing of the project, so the config, the
selectors (ACIM's thresholds file) and the simulator's readers share it without a cycle.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

MAX_CONFIG_BYTES = 1 << 20  # a config, spec or thresholds file


class ConfigError(ValueError):
    """A configuration that cannot be used; the message is one line for the user."""


def excerpt(v: Any, limit: int = 40) -> str:
    """``repr(v)``, cut to ``limit`` characters: an error line never quotes a megabyte."""
    r = repr(v)
    return r if len(r) <= limit else r[:limit - 3] + "..."


def check_regular_file(path: str | Path, what: str) -> os.stat_result:
    """Its ``stat`` when ``path`` names a regular file (through symlinks); else a one-line
    :class:`ConfigError`, before anything opens it: a FIFO would block the open for ever,
    a device or a socket never ends or fails, a directory is a mistake."""
    try:
        st = os.stat(path)
    except (OSError, ValueError) as e:
        raise ConfigError(f"cannot read {what} {excerpt(str(path))}: "
                          f"{getattr(e, 'strerror', None) or e}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = next((name for test, name in ((stat.S_ISDIR, "a directory"),
                                             (stat.S_ISFIFO, "a FIFO"),
                                             (stat.S_ISSOCK, "a socket"),
                                             (stat.S_ISCHR, "a device"),
                                             (stat.S_ISBLK, "a device"))
                     if test(st.st_mode)), "not a file")
        raise ConfigError(f"{what} {excerpt(str(path))} is {kind}, not a regular file")
    return st


def read_bounded_text(path: str | Path, what: str, limit: int = MAX_CONFIG_BYTES) -> str:
    """A small UTF-8 text file, read at most ``limit`` bytes deep: a FIFO, a device, a huge
    or a binary file is a one-line :class:`ConfigError`, never a hang, a memory blow-up or
    a traceback."""
    check_regular_file(path, what)
    try:
        with open(path, "rb") as f:
            raw = f.read(limit + 1)
    except OSError as e:
        raise ConfigError(f"cannot read {what} {excerpt(str(path))}: {e.strerror}") from None
    if len(raw) > limit:
        raise ConfigError(f"{what} {excerpt(str(path))} is larger than {limit // 1024} KiB")
    if b"\0" in raw:
        raise ConfigError(f"{what} {excerpt(str(path))} is binary, not text")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(f"{what} {excerpt(str(path))} is not UTF-8 text (byte {e.start})") from None


def parse_yaml(text: str) -> Any:
    """YAML without anchors, aliases or duplicate keys (an alias bomb of a few hundred
    bytes can take gigabytes; a duplicate key silently drops a value)."""
    import yaml

    class Loader(yaml.SafeLoader):
        def compose_node(self, parent, index):  # noqa: ANN001 (yaml's signature)
            event = self.peek_event()
            if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
                raise ConfigError(f"YAML anchors and aliases are not accepted (line {event.start_mark.line + 1})")
            return super().compose_node(parent, index)

        def construct_mapping(self, node, deep=False):  # noqa: ANN001
            seen = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=deep)
                if key in seen:
                    raise ConfigError(f"duplicate key {excerpt(key)} (line {key_node.start_mark.line + 1})")
                try:
                    seen.add(key)
                except TypeError:
                    raise ConfigError(f"unhashable key (line {key_node.start_mark.line + 1})") from None
            return super().construct_mapping(node, deep=deep)

    return yaml.load(text, Loader=Loader)  # noqa: S506 (a SafeLoader subclass)


def parse_json(text: str) -> Any:
    """JSON that refuses duplicate keys (``json`` keeps the last one silently)."""
    def pairs(items: list[tuple[str, Any]]) -> dict:
        out: dict = {}
        for k, v in items:
            if k in out:
                raise ConfigError(f"duplicate key {excerpt(k)}")
            out[k] = v
        return out

    return json.loads(text, object_pairs_hook=pairs)
