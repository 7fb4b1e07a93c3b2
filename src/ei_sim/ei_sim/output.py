"""Files the commands write (``sim --events``, ``game --out``, ``report``'s folder): written
under a temporary name beside the final one and renamed into place once complete, so an
OS error (a full disk, a missing folder, no permission) is one line and a non-zero exit,
and never leaves a half-written file under the final name.

An output that exists and is not a regular file (``/dev/stdout``, ``/dev/null``, a FIFO)
is written in place: it has no name to rename onto, and renaming over a device would
replace it.  A directory is refused.
"""

from __future__ import annotations

import os
import secrets
import stat
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterator

__all__ = ["OutputError", "atomic_path", "open_output", "write_text"]


class OutputError(Exception):
    """An output could not be written (one line for the user)."""


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _in_place(p: Path, what: str) -> bool:
    """True when ``p`` exists and is not a regular file (written in place)."""
    try:
        st = os.stat(p)
    except FileNotFoundError:
        return False
    except OSError as e:
        raise _error(what, p, e) from None
    if stat.S_ISDIR(st.st_mode):
        raise OutputError(f"cannot write {what} {str(p)!r}: it is a directory")
    return not stat.S_ISREG(st.st_mode)


def _error(what: str, p: Path, e: OSError) -> OutputError:
    return OutputError(f"cannot write {what} {str(p)!r}: {e.strerror or e}")


def _remove(tmp: Path) -> None:
    """The temporary file gone, if it is still there (renamed, never made, or a folder
    that vanished meanwhile: nothing to do)."""
    try:
        os.unlink(tmp)
    except OSError:
        pass


def _temporary(p: Path) -> Path:
    return p.with_name(f".{p.stem}.{secrets.token_hex(4)}.part{p.suffix}")


@contextmanager
def open_output(path: str | Path, what: str, mode: str = "w") -> Iterator[IO]:
    """A file to write ``path`` through; it appears under its name only when the block
    ends without an exception.  OSError (from opening, writing, closing or renaming) is
    raised as :class:`OutputError`; the temporary file is removed however it ends."""
    p = Path(path)
    if _in_place(p, what):
        try:
            with open(p, mode) as f:
                yield f
        except OSError as e:
            raise _error(what, p, e) from None
        return
    tmp = _temporary(p)
    try:  # an OSError anywhere (opening, writing, syncing, closing, renaming): one line
        with open(tmp, mode.replace("w", "x")) as f:
            os.chmod(tmp, _umask_mode())
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except OSError as e:
        raise _error(what, p, e) from None
    finally:
        _remove(tmp)


@contextmanager
def atomic_path(path: str | Path, what: str) -> Iterator[Path]:
    """A temporary path (same folder, same suffix, so a writer that picks the format by
    the suffix, such as matplotlib, still does) renamed onto ``path`` when the block ends
    without an exception; :class:`OutputError` for an OS error; never a partial file."""
    p = Path(path)
    if _in_place(p, what):
        yield p
        return
    tmp = _temporary(p)
    try:
        yield tmp
        os.replace(tmp, p)
    except OSError as e:
        raise _error(what, p, e) from None
    finally:
        _remove(tmp)


def write_text(path: str | Path, text: str, what: str) -> None:
    """``text`` written to ``path`` whole or not at all (:class:`OutputError`)."""
    with open_output(path, what) as f:
        f.write(text)
