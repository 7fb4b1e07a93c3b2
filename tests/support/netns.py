"""Hosts as Linux network namespaces, for the tests of robots on several hosts.

:class:`Net` makes one namespace per host and one "switch" namespace holding a bridge;
each host's ``eth0`` is one end of a veth pair whose other end is a port of the bridge,
so a host's link can be cut (``ip link set ... down``) without touching the host, and
packet loss is an nftables rule inside the host (``numgen random mod 100 < P drop`` on
what ``eth0`` receives).  Nothing is attached to the machine's own namespace: traffic
goes only between the namespaces the test made.

Every name starts with ``ei15-<pid>-``: :meth:`Net.close` (always called, also when a
test fails) kills every process left in the namespaces and deletes them, which deletes
their links and rules; :func:`remove_stale` removes what a killed test run (whose pid is
gone) left.  :func:`unavailable` says why the tests cannot run here (not root, no ``ip
netns``, no ``nft``).
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import signal
import subprocess
import threading
import time

PREFIX = "ei15-"
_NAME = re.compile(rf"^{PREFIX}(\d+)-")


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=20)


def unavailable() -> str:
    """Why the namespace tests cannot run here ("" when they can)."""
    if os.geteuid() != 0:
        return "network namespace tests need root (ip netns, nft)"
    for tool in ("ip", "nft"):
        if shutil.which(tool) is None:
            return f"{tool} is not installed (.ci/run installs iproute2 and nftables)"
    probe = f"{PREFIX}{os.getpid()}-probe{secrets.token_hex(2)}"
    r = _ip("netns", "add", probe, check=False)
    if r.returncode != 0:
        return f"ip netns does not work here: {r.stderr.strip()[:120]}"
    _ip("netns", "del", probe, check=False)
    return ""


def _namespaces() -> list[str]:
    r = _ip("netns", "list", check=False)
    return [line.split()[0] for line in r.stdout.splitlines() if line.strip()]


def _kill_inside(ns: str) -> None:
    r = _ip("netns", "pids", ns, check=False)
    for pid in r.stdout.split():
        try:
            os.kill(int(pid), signal.SIGKILL)
        except (ProcessLookupError, ValueError):
            pass


def _delete(ns: str) -> None:
    _kill_inside(ns)
    _ip("netns", "del", ns, check=False)


def remove_stale() -> list[str]:
    """Delete the namespaces of earlier test runs whose process is gone."""
    removed = []
    for ns in _namespaces():
        m = _NAME.match(ns)
        if m and not os.path.exists(f"/proc/{m.group(1)}"):
            _delete(ns)
            removed.append(ns)
    return removed


class Net:
    """``hosts`` network namespaces on one bridge, host j at ``10.a.b.(j+1)/24``."""

    def __init__(self, hosts: list[str]):
        self.tag = f"{PREFIX}{os.getpid()}-{secrets.token_hex(3)}"
        self.hosts = list(hosts)
        self.ns = {h: f"{self.tag}-{h}" for h in hosts}
        self.switch = f"{self.tag}-sw"
        a, b = 100 + secrets.randbelow(100), secrets.randbelow(250)
        self.addr = {h: f"10.{a}.{b}.{j + 1}" for j, h in enumerate(hosts)}
        self.port = {h: f"p{j}" for j, h in enumerate(hosts)}
        self.procs: list[subprocess.Popen] = []
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    def _build(self) -> None:
        sw = self.switch
        _ip("netns", "add", sw)
        _ip("-n", sw, "link", "set", "lo", "up")
        _ip("-n", sw, "link", "add", "br0", "type", "bridge")
        _ip("-n", sw, "link", "set", "br0", "up")
        for h in self.hosts:
            ns, port = self.ns[h], self.port[h]
            _ip("netns", "add", ns)
            tmp = f"e{secrets.token_hex(5)}"  # a name in our namespace for an instant
            _ip("link", "add", tmp + "a", "type", "veth", "peer", "name", tmp + "b")
            try:
                _ip("link", "set", tmp + "a", "netns", ns)
                _ip("link", "set", tmp + "b", "netns", sw)
            except subprocess.CalledProcessError:
                _ip("link", "del", tmp + "a", check=False)
                raise
            _ip("-n", ns, "link", "set", tmp + "a", "name", "eth0")
            _ip("-n", sw, "link", "set", tmp + "b", "name", port)
            _ip("-n", sw, "link", "set", port, "master", "br0", "up")
            _ip("-n", ns, "addr", "add", f"{self.addr[h]}/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "route", "add", "default", "dev", "eth0")  # multicast has a way out

    # ------------------------------------------------------------ running

    def command(self, host: str, argv: list[str]) -> list[str]:
        return ["ip", "netns", "exec", self.ns[host], *argv]

    def popen(self, host: str, argv: list[str], env: dict[str, str], **kw) -> subprocess.Popen:
        p = subprocess.Popen(self.command(host, argv), env=env, stdin=subprocess.DEVNULL,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             start_new_session=True, **kw)
        self.procs.append(p)
        return follow(p)

    # ------------------------------------------------------------ faults

    def link(self, host: str, up: bool) -> None:
        """Cut or restore ``host``'s link (its port on the switch)."""
        _ip("-n", self.switch, "link", "set", self.port[host], "up" if up else "down")

    def loss(self, host: str, percent: int) -> None:
        """Drop ``percent`` % of what ``host`` receives on its link, at random."""
        rules = (f"table inet eiloss {{ chain input {{ type filter hook input priority 0; "
                 f"policy accept; iifname \"eth0\" numgen random mod 100 < {int(percent)} "
                 "counter drop; }; }")
        subprocess.run(self.command(host, ["nft", "-f", "-"]), input=rules, text=True,
                       check=True, capture_output=True, timeout=20)

    def dropped(self, host: str) -> int:
        """Packets the loss rule of ``host`` dropped so far."""
        r = subprocess.run(self.command(host, ["nft", "-j", "list", "table", "inet", "eiloss"]),
                           capture_output=True, text=True, check=True, timeout=20)
        for item in json.loads(r.stdout)["nftables"]:
            rule = item.get("rule")
            if rule:
                for e in rule["expr"]:
                    if "counter" in e:
                        return int(e["counter"]["packets"])
        return 0

    def link_bytes(self, host: str) -> int:
        """Bytes received plus sent on ``host``'s link so far."""
        r = _ip("-n", self.ns[host], "-s", "-j", "link", "show", "eth0")
        stats = json.loads(r.stdout)[0]["stats64"]
        return int(stats["rx"]["bytes"]) + int(stats["tx"]["bytes"])

    # ------------------------------------------------------------ the end

    def close(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        for p in self.procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        for ns in [*self.ns.values(), self.switch]:
            _delete(ns)

    def left(self) -> list[str]:
        """This net's namespaces still there (none after close)."""
        return [ns for ns in _namespaces() if ns.startswith(self.tag)]

    def __enter__(self) -> "Net":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def follow(p: subprocess.Popen) -> subprocess.Popen:
    """``p`` with its stderr read as it comes, on a thread (``p.err_lines``, ``p.err_done``),
    for :func:`wait_line` and :func:`finish`; ``p`` needs ``stderr=PIPE`` and text mode."""
    p.err_lines, p.err_done = [], threading.Event()

    def read() -> None:
        for line in p.stderr:
            p.err_lines.append(line)
        p.err_done.set()

    threading.Thread(target=read, daemon=True).start()
    return p


def wait_line(p: subprocess.Popen, needle: str, timeout: float) -> None:
    """Wait until ``p`` (from :meth:`Net.popen` or :func:`follow`) wrote a stderr line containing ``needle``
    (TimeoutError when not in time)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if any(needle in line for line in p.err_lines):
            return
        if p.poll() is not None and p.err_done.is_set():
            break
        time.sleep(0.05)
    raise TimeoutError(f"{needle!r} not seen in {timeout:g} s; stderr: {stderr(p)[-800:]}")


def stderr(p: subprocess.Popen) -> str:
    return "".join(p.err_lines)


def finish(p: subprocess.Popen, timeout: float) -> tuple[int, str, str]:
    """Wait for ``p``; (exit status, stdout, stderr)."""
    out = p.stdout.read() if p.wait(timeout) is not None else ""
    p.err_done.wait(5)
    return p.returncode, out, stderr(p)
