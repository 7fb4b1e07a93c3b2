"""Robots on several hosts, the pure part: robot id ranges, peer lists, the join
protocol's messages and the simulator's book of which host runs which robots.

No rclpy here (:mod:`ei_sim.ros.hosts` is the shell).  The protocol, in two latched
topics (docs/hosts.md), each message sealed in an :class:`ei_sim.auth.Envelope` (HMAC
under the run's shared key, the run token, a counter):

* the simulator's host publishes the **trial** on ``/trial/config``: the trial config,
  seed, run token, its version, the robot ids it expects from other hosts, its state
  (:class:`TrialState`) and its answer to every request so far (``replies``: nonce ->
  accepted ids or the reason of a refusal).  A robot host takes its config and seed
  from there, never from a file;
* a robot host that heard a trial publishes a **join request** for it on ``/trial/join``:
  ``{"nonce", "version", "ids", "host"}`` (the nonce names this process; ``version`` the
  project's), sealed with that trial's run token.

A request is refused when the trial is no longer joining, when its version differs, when
it asks for ids the trial does not have or runs on the simulator's host, or for ids
another host already runs.  Every message is checked (JSON object, types, sizes) before
it is used.
"""

from __future__ import annotations

import ipaddress
import json
import re
import socket
from dataclasses import dataclass, field
from enum import Enum

from ei_coordination.config import ConfigError

from ei_sim.auth import json_object

__all__ = ["JoinBook", "MAX_MESSAGE", "PROJECT_VERSION", "TrialAnnouncement", "TrialState",
           "JoinRequest", "check_peers_reachable", "format_ids", "parse_ids", "parse_peers"]

MAX_MESSAGE = 1 << 20  # bytes: the largest protocol message taken
MAX_PEERS = 64
MAX_HOSTS_REPLIES = 256  # replies kept in the announcement (the oldest refusals go first)
DDS_PORT_BASE = 7400  # RTPS: discovery of domain d on 7400 + 250 d (UDP)


def _project_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ei-foraging")
    except PackageNotFoundError:  # pragma: no cover - always installed (editable)
        return "unknown"


#: what a robot host must share with the simulator's host ("project version / protocol")
PROJECT_VERSION = f"{_project_version()}/hosts-2"


class TrialState(str, Enum):
    """The states of a multi-host run, as the announcement carries them: the one table
    both sides use (the simulator's host sets them, a robot host reads them)."""

    JOINING = "joining"  # waiting for the robot hosts; requests are answered
    RUNNING = "running"  # every remote robot has its host; the trial runs
    OVER = "over"  # the trial ended (the summary is out); the robot hosts exit 0
    ABORTED = "aborted"  # the simulator gave up before the trial started (a host missing)

    @classmethod
    def parse(cls, text) -> "TrialState":
        """ValueError, naming the states, for anything not in the table."""
        try:
            return cls(text)
        except ValueError:
            raise ValueError(f"state: unknown {str(text)[:20]!r} (expected one of "
                             f"{', '.join(s.value for s in cls)})") from None


#: why a request is refused in each state but joining
_CLOSED = {TrialState.RUNNING: "the trial has started already (every remote robot has its host)",
           TrialState.OVER: "the trial is over; start a new run",
           TrialState.ABORTED: "the simulator gave up waiting for the robot hosts"}


# ------------------------------------------------------------------ input


def parse_ids(text: str, what: str = "--ids", robots: int | None = None) -> list[int]:
    """``20-38`` or ``0,2,4`` or a mix (``0-2,7``): sorted robot ids; ConfigError when
    malformed, empty, overlapping, or (with ``robots``) outside ``[0, robots)``."""
    if not isinstance(text, str) or not text.strip():
        raise ConfigError(f"{what}: expected robot ids such as 20-38 or 0,2,4, got {str(text)[:40]!r}")
    if len(text) > 10000:
        raise ConfigError(f"{what}: too long ({len(text)} characters)")
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d{1,6})(?:\s*-\s*(\d{1,6}))?", part)
        if m is None:
            raise ConfigError(f"{what}: {part[:40]!r} is not an id or a range a-b "
                              "(expected e.g. 20-38 or 0,2,4)")
        a = int(m.group(1))
        b = int(m.group(2)) if m.group(2) is not None else a
        if b < a:
            raise ConfigError(f"{what}: range {part!r} runs backwards")
        out.extend(range(a, b + 1))
    seen: set[int] = set()
    dup = sorted({i for i in out if i in seen or seen.add(i)})
    if dup:
        raise ConfigError(f"{what}: overlapping ids {format_ids(dup)}")
    if robots is not None:
        outside = [i for i in out if not 0 <= i < robots]
        if outside:
            raise ConfigError(f"{what}: ids {format_ids(outside)} are outside the trial's "
                              f"robots 0-{robots - 1}")
    return sorted(out)


def format_ids(ids) -> str:
    """Sorted ids as compact ranges: ``[0, 1, 2, 5]`` -> ``0-2,5``."""
    ids = sorted(set(int(i) for i in ids))
    parts, j = [], 0
    while j < len(ids):
        k = j
        while k + 1 < len(ids) and ids[k + 1] == ids[k] + 1:
            k += 1
        parts.append(str(ids[j]) if j == k else f"{ids[j]}-{ids[k]}")
        j = k + 1
    return ",".join(parts)


_LABEL = re.compile(r"(?!-)[A-Za-z0-9-]{1,63}(?<!-)")


def parse_peers(text: str) -> list[str]:
    """``--peers HOST,HOST,...``: IPv4/IPv6 addresses or host names; ConfigError when
    malformed (an empty entry, a bad name, a duplicate, more than 64)."""
    if not isinstance(text, str) or not text.strip():
        raise ConfigError("--peers: expected HOST[,HOST...] (addresses or host names), got an empty list")
    peers = [p.strip() for p in text.split(",")]
    if len(peers) > MAX_PEERS:
        raise ConfigError(f"--peers: at most {MAX_PEERS} hosts, got {len(peers)}")
    for p in peers:
        if not p:
            raise ConfigError(f"--peers: empty entry in {text[:80]!r} (expected HOST[,HOST...])")
        if not _valid_host(p):
            raise ConfigError(f"--peers: {p[:60]!r} is neither an IP address nor a host name")
    dup = sorted({p for p in peers if peers.count(p) > 1})
    if dup:
        raise ConfigError(f"--peers: {dup[0]!r} is given twice")
    return peers


def _valid_host(p: str) -> bool:
    try:
        ipaddress.ip_address(p)
        return True
    except ValueError:
        pass
    if len(p) > 253 or re.fullmatch(r"[\d.]+", p):  # all digits and dots: a bad address
        return False
    return all(_LABEL.fullmatch(label) for label in p.rstrip(".").split("."))


def check_peers_reachable(peers: list[str], domain_id: int) -> None:
    """ConfigError for the first peer that does not resolve or that this host has no
    route to (a UDP socket connected to its discovery port: no packet is sent)."""
    port = DDS_PORT_BASE + 250 * domain_id
    for p in peers:
        try:
            infos = socket.getaddrinfo(p, port, type=socket.SOCK_DGRAM)
        except (socket.gaierror, UnicodeError) as e:
            raise ConfigError(f"--peers: cannot resolve {p!r}: "
                              f"{getattr(e, 'strerror', None) or e}") from None
        err = None
        for family, kind, proto, _, addr in infos:
            try:
                with socket.socket(family, kind, proto) as s:
                    s.connect(addr)
                err = None
                break
            except OSError as e:
                err = e
        if err is not None:
            raise ConfigError(f"--peers: {p!r} is unreachable from this host: "
                              f"{err.strerror or err}")


# ------------------------------------------------------------------ messages


def _load(text: str, what: str) -> dict:
    return json_object(text, MAX_MESSAGE, what)


def _int_list(v, what: str) -> list[int]:
    if (not isinstance(v, list) or len(v) > 100000
            or not all(isinstance(i, int) and not isinstance(i, bool) and 0 <= i < 10**6 for i in v)):
        raise ValueError(f"{what}: not a list of robot ids")
    return [int(i) for i in v]


def _str(v, what: str, limit: int = 200) -> str:
    if not isinstance(v, str) or len(v) > limit:
        raise ValueError(f"{what}: not a string of at most {limit} characters")
    return v


@dataclass(frozen=True)
class JoinRequest:
    nonce: str
    version: str
    ids: list[int]
    host: str

    def to_json(self) -> str:
        return json.dumps({"nonce": self.nonce, "version": self.version, "ids": self.ids,
                           "host": self.host}, sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "JoinRequest":
        d = _load(text, "join request")
        return cls(nonce=_str(d.get("nonce"), "nonce", 64), version=_str(d.get("version"), "version"),
                   ids=_int_list(d.get("ids"), "ids"), host=_str(d.get("host", ""), "host"))


@dataclass(frozen=True)
class TrialAnnouncement:
    """What ``/trial/config`` carries: the trial, and the answers to the join requests."""

    version: str
    config: str  # the TrialConfig as JSON (ei_coordination.ros.parameters.config_json)
    seed: int
    run_token: int
    remote: list[int]  # ids the simulator expects from other hosts
    replies: dict[str, dict] = field(default_factory=dict)  # nonce -> {"ids"} | {"refused"}
    state: TrialState = TrialState.JOINING

    def to_json(self) -> str:
        return json.dumps({"version": self.version, "config": self.config, "seed": self.seed,
                           "run_token": self.run_token, "remote": self.remote,
                           "replies": self.replies, "state": TrialState(self.state).value},
                          sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "TrialAnnouncement":
        d = _load(text, "trial announcement")
        seed, token = d.get("seed"), d.get("run_token")
        for name, v, hi in (("seed", seed, 2**63), ("run_token", token, 2**51)):
            if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < hi:
                raise ValueError(f"{name}: not an integer in [0, {hi})")
        replies = d.get("replies", {})
        if not isinstance(replies, dict) or not all(
                isinstance(k, str) and isinstance(r, dict) for k, r in replies.items()):
            raise ValueError("replies: not an object of objects")
        state = TrialState.parse(d.get("state", "joining"))
        return cls(version=_str(d.get("version"), "version"),
                   config=_str(d.get("config"), "config", MAX_MESSAGE), seed=seed, run_token=token,
                   remote=_int_list(d.get("remote"), "remote"), replies=replies, state=state)

    def reply_to(self, nonce: str) -> tuple[list[int] | None, str | None]:
        """(accepted ids, None), (None, reason) or (None, None) when not answered yet."""
        r = self.replies.get(nonce)
        if r is None:
            return None, None
        if "refused" in r:
            return None, str(r["refused"])[:300]
        try:
            return _int_list(r.get("ids"), "ids"), None
        except ValueError:
            return None, "malformed reply"


# ------------------------------------------------------------------ the book


@dataclass
class JoinBook:
    """The simulator's side: which remote host runs which robots."""

    robots: int
    remote: list[int]
    version: str = PROJECT_VERSION
    owner: dict[int, str] = field(default_factory=dict)  # robot id -> nonce of its host
    replies: dict[str, dict] = field(default_factory=dict)
    hosts: dict[str, str] = field(default_factory=dict)  # nonce -> host label
    state: TrialState = TrialState.JOINING

    def request(self, req: JoinRequest) -> tuple[bool, str]:
        """Decide on a request: (True, "") when accepted, else (False, reason).  A
        request seen before gets the same answer again."""
        if req.nonce in self.replies:
            r = self.replies[req.nonce]
            return ("refused" not in r), r.get("refused", "")
        reason = self._refusal(req)
        if reason:
            self.replies[req.nonce] = {"refused": reason}
            refused = [k for k, r in self.replies.items() if "refused" in r]
            for k in refused[:max(0, len(self.replies) - MAX_HOSTS_REPLIES)]:
                del self.replies[k]
            return False, reason
        for i in req.ids:
            self.owner[i] = req.nonce
        self.replies[req.nonce] = {"ids": list(req.ids)}
        self.hosts[req.nonce] = req.host
        return True, ""

    def _refusal(self, req: JoinRequest) -> str:
        if self.state != TrialState.JOINING:
            return _CLOSED[TrialState(self.state)]
        if req.version != self.version:
            return (f"version {req.version!r} differs from the simulator's {self.version!r}; "
                    "run the same version of the project on every host")
        if not req.ids:
            return "asks for no robots"
        outside = [i for i in req.ids if not 0 <= i < self.robots]
        if outside:
            return (f"asks for robots {format_ids(outside)}, outside the trial's robots "
                    f"0-{self.robots - 1}")
        remote = set(self.remote)
        local = [i for i in req.ids if i not in remote]
        if local:
            return (f"asks for robots {format_ids(local)}, which the simulator's host runs "
                    f"(it expects {format_ids(self.remote)} from other hosts)")
        taken = [i for i in req.ids if i in self.owner]
        if taken:
            other = self.hosts.get(self.owner[taken[0]], "another host")
            return f"asks for robots {format_ids(taken)}, which {other} already runs"
        return ""

    @property
    def missing(self) -> list[int]:
        return [i for i in self.remote if i not in self.owner]

    @property
    def complete(self) -> bool:
        return not self.missing

    def accepted_hosts(self) -> dict[str, str]:
        return {n: self.hosts[n] for n, r in self.replies.items() if "ids" in r}
