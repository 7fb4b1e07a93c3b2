"""Who belongs to a multi-host run: the hosts' shared key and the sealed envelope every
message of the hosts' protocol travels in (docs/hosts.md, "The shared key").

No rclpy here.  A run's hosts share a 256-bit key (``ei-forage keygen PATH`` writes one,
readable by its owner only).  Every protocol message (join request, trial announcement
with its answers, heartbeat) is a JSON envelope::

    {"kind": "join"|"trial"|"beat", "from": SENDER, "token": RUN_TOKEN, "n": COUNTER,
     "body": "<the message's own JSON>", "mac": "<64 hex digits>"}

``mac`` is HMAC-SHA256 under the key of the kind, the sender, the run token, the counter
and the body's bytes (:func:`mac`).  A receiver (:class:`Opener`) takes an envelope only
when its MAC verifies and its counter is larger than every counter it took before from
the same sender, of the same kind, in the same run: a stranger without the key can
neither forge a message nor replay one (the run token, random per run, keeps a message
of an earlier run out of this one).  Anything else is dropped and counted by why.

Without a key (``--insecure``), envelopes carry no MAC and are taken when well formed
and fresh (counters still refuse a replay; nothing refuses a forgery).
"""

from __future__ import annotations

import hmac
import json
import os
import secrets
import stat
import tempfile
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from ei_coordination.config import ConfigError

__all__ = ["ENV_KEY_FILE", "KEY_BYTES", "Envelope", "Opener", "Sealer", "key_for_run", "load_key",
           "mac", "write_key_file"]

ENV_KEY_FILE = "EI_FORAGING_KEY_FILE"
KEY_BYTES = 32
KINDS = ("join", "trial", "beat")
MAX_ENVELOPE = (1 << 20) + 4096  # the body (hosts.MAX_MESSAGE) and the envelope's fields
MAX_SENDERS = 1024  # counters kept per kind (the oldest senders are forgotten first)
_DOMAIN = b"ei-forage/hosts-1/mac\0"
_KEY_HELP = ("make one with `ei-forage keygen run.key`, copy it to every host of the run "
             "and pass --key-file run.key (or set EI_FORAGING_KEY_FILE)")


# ------------------------------------------------------------------ the key


def key_help() -> str:
    """How to make and use a key (the end of every 'no key' line)."""
    return _KEY_HELP


def write_key_file(path: str | Path) -> Path:
    """A fresh random key as 64 hex digits in a new file readable by its owner only
    (mode 0600); ConfigError (one line) when the path exists or cannot be written.  The
    key is written to a temporary file beside it and linked under the final name, so a
    failed write never leaves a key file behind."""
    p = Path(path)
    if p.exists() or p.is_symlink():
        raise ConfigError(f"key file {str(p)!r} exists already; remove it first or give "
                          "another path (a run's hosts must share one key)")
    parent = p.parent if str(p.parent) else Path(".")
    text = secrets.token_hex(KEY_BYTES) + "\n"
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", dir=parent)  # mode 0600
    except OSError as e:
        raise ConfigError(f"cannot write key file {str(p)!r}: {e.strerror or e}") from None
    try:
        try:
            with os.fdopen(fd, "w") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            os.link(tmp, p)  # fails when the name was taken meanwhile: never overwritten
        except OSError as e:
            raise ConfigError(f"cannot write key file {str(p)!r}: {e.strerror or e}") from None
    finally:
        try:
            os.unlink(tmp)
        except OSError:
            pass
    return p


def load_key(path: str | Path) -> bytes:
    """The key in ``path``; ConfigError (one line) when it is not a regular file, is
    readable by others than its owner, or does not hold 64 hex digits."""
    p = str(path)
    try:
        st = os.stat(p)
    except OSError as e:
        raise ConfigError(f"cannot read key file {p!r}: {e.strerror or e}; {_KEY_HELP}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"key file {p!r} is not a regular file")
    if st.st_mode & 0o077:
        raise ConfigError(f"key file {p!r} is readable by others than its owner "
                          f"(mode {stat.S_IMODE(st.st_mode):04o}); `chmod 600 {p}`")
    try:
        with open(p, "rb") as f:
            raw = f.read(1025)
    except OSError as e:
        raise ConfigError(f"cannot read key file {p!r}: {e.strerror or e}") from None
    text = raw.decode("ascii", "replace").strip()
    if len(text) != 2 * KEY_BYTES or any(c not in "0123456789abcdefABCDEF" for c in text):
        raise ConfigError(f"key file {p!r} does not hold a key ({2 * KEY_BYTES} hex digits); "
                          f"{_KEY_HELP}")
    return bytes.fromhex(text)


def key_for_run(key_file: str | None, insecure: bool, what: str) -> bytes | None:
    """The key a multi-host command uses: ``--key-file``, else ``EI_FORAGING_KEY_FILE``;
    None with ``insecure``.  ConfigError (one line, saying how to make a key) when there
    is none, or when both a key and ``--insecure`` are given."""
    path = key_file if key_file is not None else (os.environ.get(ENV_KEY_FILE) or None)
    if insecure:
        if key_file is not None:
            raise ConfigError("--insecure and --key-file contradict each other; give one")
        return None
    if path is None:
        raise ConfigError(f"{what} needs the run's shared key: {_KEY_HELP}; "
                          "--insecure runs without one (anyone on the network can join)")
    return load_key(path)


# ------------------------------------------------------------------ envelopes


def mac(key: bytes, kind: str, sender: str, token: int, counter: int, body: str) -> str:
    """HMAC-SHA256 of everything an envelope says, each field length-prefixed."""
    parts = [kind.encode(), sender.encode(), str(int(token)).encode(), str(int(counter)).encode(),
             body.encode()]
    msg = _DOMAIN + b"".join(len(x).to_bytes(4, "big") + x for x in parts)
    return hmac.digest(key, msg, "sha256").hex()


def json_object(text: object, limit: int, what: str = "") -> dict:
    """``text`` read as one JSON object: ValueError (one line, after ``what: `` if given)
    when it is not a string of at most ``limit`` characters holding one, however it fails
    (bad JSON, nesting too deep for the parser, another JSON value).  Every message from
    the network is read through it: the envelopes here and the protocol's messages
    (``ei_sim.hosts``)."""
    where = f"{what}: " if what else ""
    if not isinstance(text, str) or len(text) > limit:
        raise ValueError(f"{where}not a string of at most {limit} bytes")
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{where}not JSON ({e.msg})") from None
    except RecursionError:
        raise ValueError(f"{where}not JSON (nested too deep)") from None
    if not isinstance(d, dict):
        raise ValueError(f"{where}not a JSON object")
    return d


@dataclass(frozen=True)
class Envelope:
    kind: str
    sender: str
    token: int
    counter: int
    body: str
    mac: str = ""

    def to_json(self) -> str:
        return json.dumps({"kind": self.kind, "from": self.sender, "token": self.token,
                           "n": self.counter, "body": self.body, "mac": self.mac},
                          sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "Envelope":
        """ValueError when not a well-formed envelope (nothing is verified here)."""
        d = json_object(text, MAX_ENVELOPE)
        kind, sender, token, n = d.get("kind"), d.get("from"), d.get("token"), d.get("n")
        body, tag = d.get("body"), d.get("mac", "")
        if kind not in KINDS:
            raise ValueError(f"unknown kind {str(kind)[:20]!r}")
        if not isinstance(sender, str) or not 0 < len(sender) <= 64:
            raise ValueError("from: not a string of 1-64 characters")
        for name, v, hi in (("token", token, 2**51), ("n", n, 2**63)):
            if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < hi:
                raise ValueError(f"{name}: not an integer in [0, {hi})")
        if not isinstance(body, str):
            raise ValueError("body: not a string")
        if not isinstance(tag, str) or len(tag) > 64:
            raise ValueError("mac: not a string of at most 64 hex digits")
        return cls(kind=kind, sender=sender, token=token, counter=n, body=body, mac=tag)


@dataclass
class Sealer:
    """One sender's side: envelopes of one kind, numbered 1, 2, 3, ..."""

    key: bytes | None
    kind: str
    sender: str
    counter: int = 0

    def seal(self, body: str, token: int) -> str:
        self.counter += 1
        tag = mac(self.key, self.kind, self.sender, token, self.counter, body) if self.key else ""
        return Envelope(self.kind, self.sender, int(token), self.counter, body, tag).to_json()


@dataclass
class Opener:
    """A receiver's side: verifies, refuses replays, counts what it dropped and why
    (``malformed``, ``unauthenticated``: the MAC failed or is missing, ``replayed``: a
    counter not above the last one taken, ``other run``: a run token not wanted)."""

    key: bytes | None
    kinds: tuple[str, ...] = KINDS
    last: dict[tuple[str, str, int], int] = field(default_factory=dict)
    dropped: Counter = field(default_factory=Counter)

    def open(self, text: str, tokens: set[int] | None = None) -> Envelope | None:
        """The envelope when it is authentic, fresh, of a wanted kind and (with
        ``tokens``) of one of those runs; otherwise None, counted in ``dropped``."""
        try:
            env = Envelope.from_json(text)
        except ValueError:
            self.dropped["malformed"] += 1
            return None
        if env.kind not in self.kinds:
            self.dropped["malformed"] += 1
            return None
        if not self.authentic(env):
            self.dropped["unauthenticated"] += 1
            return None
        if tokens is not None and env.token not in tokens:
            self.dropped["other run"] += 1
            return None
        slot = (env.kind, env.sender, env.token)
        if env.counter <= self.last.get(slot, 0):
            self.dropped["replayed"] += 1
            return None
        if slot not in self.last and len(self.last) >= MAX_SENDERS:
            del self.last[next(iter(self.last))]
        self.last[slot] = env.counter
        return env

    def authentic(self, env: Envelope) -> bool:
        if self.key is None:
            return env.mac == ""
        want = mac(self.key, env.kind, env.sender, env.token, env.counter, env.body)
        return hmac.compare_digest(want, env.mac)

    @property
    def total_dropped(self) -> int:
        return sum(self.dropped.values())
