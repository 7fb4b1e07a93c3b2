"""DDS isolation and hygiene of a run: its own domain, localhost-only discovery, and the
Fast DDS shared-memory files it leaves removed.

Each run gets its own ``ROS_DOMAIN_ID`` (a free one, chosen at random) and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, so that concurrent runs and other
developers' graphs never see each other (:func:`isolated_env`, used by the launcher and
the tests).  No rclpy here.
"""

from __future__ import annotations

import os
import random
from contextlib import contextmanager
from pathlib import Path
from typing import Collection, Iterator

__all__ = ["DISCOVERY_VARIABLES", "DOMAIN_RANGE", "DOMAIN_RANGE_VARIABLE", "FASTDDS_LOG",
           "HOSTS_PROFILE", "MAX_DOMAIN_ID", "adopt_log_profile", "adopt_profile",
           "domain_in_use", "domain_range", "domain_slice", "environment_domain_id", "fastdds_profile",
           "fastdds_segments", "isolated_env", "network_env", "pick_domain_id", "remove_segments",
           "remove_stale_segments", "ros_log_dir", "shm_cleanup"]

#: what rcl reads at init to choose how discovery reaches peers (isolated_env sets them)
DISCOVERY_VARIABLES = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY")
#: the Fast DDS profile of runs over several hosts: a lost packet is asked for again
#: within 50 ms instead of up to 3 s (Fast DDS's default heartbeat period), which at 5%
#: loss makes a lockstep run some 50 times faster (docs/hosts.md)
HOSTS_PROFILE = Path(__file__).with_name("fastdds_hosts.xml")
#: the largest ROS domain id Fast DDS can use: above it the ports its default port mapping
#: gives a participant pass 65535 (every bound on a domain id here is this one)
MAX_DOMAIN_ID = 232
#: launcher runs; 0-101 default/common, 100-140 kept for developers
DOMAIN_RANGE = (150, MAX_DOMAIN_ID)
#: narrows the launcher's (and the tests') picks to ``LO-HI`` inside 0-MAX_DOMAIN_ID, e.g.
#: one slice a pytest-xdist worker or a CI job sharing the machine (docs/ros.md,
#: "Launcher": isolation)
DOMAIN_RANGE_VARIABLE = "EI_FORAGING_DOMAIN_RANGE"
#: the file, in ROS 2's log directory, that Fast DDS's own log of our runs goes to
#: (docs/ros.md, "Fast DDS's own log"): its errors, such as the shared-memory port races of
#: many participants starting at once, which it recovers from, stay off the user's stderr
FASTDDS_LOG = "fastdds.log"
_PROFILE_VARIABLE = "FASTDDS_DEFAULT_PROFILES_FILE"
_OUR_PROFILES = ("ei_fastdds.xml", "ei_fastdds_hosts.xml")  # what fastdds_profile writes


# ------------------------------------------------------------------ isolation


def socket_rows(protocol: str) -> list[list[str]]:
    """The rows of ``/proc/net/<protocol>`` and ``<protocol>6`` (``udp``, ``tcp``), split
    into fields, each with its local port (field 1's hexadecimal tail) checked present."""
    rows = []
    for name in (f"/proc/net/{protocol}", f"/proc/net/{protocol}6"):
        try:
            lines = Path(name).read_text().splitlines()[1:]
        except OSError:
            continue
        rows.extend(f for f in (line.split() for line in lines) if len(f) > 1 and ":" in f[1])
    return rows


def local_port(row: list[str]) -> int:
    return int(row[1].rsplit(":", 1)[1], 16)


def _bound_udp_ports() -> set[int]:
    return {local_port(r) for r in socket_rows("udp")}


def domain_in_use(domain_id: int, bound: set[int] | None = None) -> bool:
    """True if a DDS participant on this machine has a port of ``domain_id`` open
    (RTPS ports are 7400 + 250 * domain + offsets below 250)."""
    bound = _bound_udp_ports() if bound is None else bound
    base = 7400 + 250 * domain_id
    return any(base <= p < base + 250 for p in bound)


def domain_range(env: dict[str, str] | None = None) -> tuple[int, int]:
    """The range the launcher picks its domain in: :data:`DOMAIN_RANGE_VARIABLE`'s
    ``LO-HI`` if set, else :data:`DOMAIN_RANGE`; raises ValueError naming the variable for
    a malformed one."""
    text = (os.environ if env is None else env).get(DOMAIN_RANGE_VARIABLE)
    if text is None:
        return DOMAIN_RANGE
    lo, sep, hi = text.strip().partition("-")
    try:
        if not sep:
            raise ValueError
        lo_i, hi_i = int(lo), int(hi)
    except ValueError:
        raise ValueError(f"{DOMAIN_RANGE_VARIABLE} must be LO-HI (domain ids), got {text!r}") from None
    if not 0 <= lo_i <= hi_i <= MAX_DOMAIN_ID:
        raise ValueError(f"{DOMAIN_RANGE_VARIABLE} must be LO-HI with "
                         f"0 <= LO <= HI <= {MAX_DOMAIN_ID}, got {text!r}")
    return lo_i, hi_i


def domain_slice(index: int, count: int) -> str:
    """Slice ``index`` of ``count`` disjoint slices of :data:`DOMAIN_RANGE`, as
    :data:`DOMAIN_RANGE_VARIABLE`'s ``LO-HI`` (one a job of several sharing the machine,
    e.g. a pytest-xdist worker)."""
    lo, hi = DOMAIN_RANGE
    size = (hi - lo + 1) // count
    if not 0 <= index < count or size < 1:
        raise ValueError(f"no slice {index} of {count} in {lo}-{hi}")
    return f"{lo + index * size}-{lo + (index + 1) * size - 1}"


def pick_domain_id(lo: int | None = None, hi: int | None = None,
                   rng: random.Random | None = None, avoid: Collection[int] = ()) -> int:
    """A random domain id in [lo, hi] (by default :func:`domain_range`) that no participant
    on this machine uses; not one of ``avoid`` (a domain a run just failed in) unless
    nothing else is free."""
    if lo is None or hi is None:
        lo, hi = domain_range()
    rng = rng or random.SystemRandom()
    bound = _bound_udp_ports()
    candidates = [d for d in range(lo, hi + 1) if not domain_in_use(d, bound)]
    if not candidates:
        raise RuntimeError(f"no free ROS domain id in [{lo}, {hi}]")
    return rng.choice([d for d in candidates if d not in avoid] or candidates)


def isolated_env(domain_id: int, base: dict[str, str] | None = None, *,
                 hosts: bool = False) -> dict[str, str]:
    """An environment for a child process of a run isolated in ``domain_id``; its Fast DDS
    profile is :func:`fastdds_profile`'s (``hosts``: with :data:`HOSTS_PROFILE`'s settings)
    unless ``FASTDDS_DEFAULT_PROFILES_FILE`` names one already."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated; conflicts with the range setting
    if _PROFILE_VARIABLE not in env or Path(env[_PROFILE_VARIABLE]).name in _OUR_PROFILES:
        # not the user's: none, or ours of an enclosing run (a test's, a launcher's), which
        # is the other variant when this run spans hosts and that one did not
        env.pop(_PROFILE_VARIABLE, None)
        profile = fastdds_profile(env, hosts=hosts)
        if profile is not None:
            env[_PROFILE_VARIABLE] = str(profile)
    return env


def network_env(domain_id: int, peers: list[str] | None = None,
                base: dict[str, str] | None = None) -> dict[str, str]:
    """An environment for the processes of a run spread over several hosts
    (docs/hosts.md): discovery over the subnet (multicast), or, with ``peers``, exactly
    these hosts (``ROS_STATIC_PEERS``, unicast, besides this host's own processes;
    rmw_fastrtps contacts static peers whatever the range, and ``LOCALHOST`` keeps the
    multicast off).  ``FASTDDS_BUILTIN_TRANSPORTS`` (e.g. ``UDPv4``) passes through (it
    takes effect with subnet discovery only: ``LOCALHOST`` brings rmw_fastrtps's own
    shared memory and UDP transports, docs/hosts.md, "Discovery"); the
    writers' heartbeat comes from :data:`HOSTS_PROFILE` unless
    ``FASTDDS_DEFAULT_PROFILES_FILE`` names a profile already."""
    env = isolated_env(domain_id, base, hosts=True)
    if peers:
        env["ROS_STATIC_PEERS"] = ";".join(peers)
    else:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    return env


def adopt_profile(env: dict[str, str]) -> None:
    """Give this process the Fast DDS profile of ``env`` (an :func:`isolated_env` or
    :func:`network_env`) for good: Fast DDS reads it when the process's first participant is
    made (at its first node, after rclpy.init), so it cannot be set only around init like
    the discovery variables."""
    mine = os.environ.get(_PROFILE_VARIABLE)
    if _PROFILE_VARIABLE in env and (mine is None or Path(mine).name in _OUR_PROFILES):
        os.environ[_PROFILE_VARIABLE] = env[_PROFILE_VARIABLE]  # a user's own stays


def adopt_log_profile() -> None:
    """This process's Fast DDS log to ``fastdds.log`` (:func:`fastdds_profile`), for a
    command of ours that joins the user's own domain rather than a run's (``ei-forage
    replay``); a profile the user named stays, and Fast DDS then logs as it says."""
    profile = fastdds_profile()
    if profile is not None:
        adopt_profile({_PROFILE_VARIABLE: str(profile)})


def environment_domain_id(env: dict[str, str] | None = None) -> int:
    """``ROS_DOMAIN_ID`` of the environment as rcl reads it (unset or empty: 0); ValueError
    naming it when it is not a domain id Fast DDS can use (0-232: above, the ports it
    computes overflow, and it prints to stdout and exits 1)."""
    text = (os.environ if env is None else env).get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return 0
    try:
        domain = int(text)
    except ValueError:
        domain = -1
    if not 0 <= domain <= MAX_DOMAIN_ID:
        raise ValueError(f"ROS_DOMAIN_ID must be a domain id in 0-{MAX_DOMAIN_ID}, "
                         f"got {text[:40]!r}")
    return domain


# ------------------------------------------------------------ Fast DDS's own log


def ros_log_dir(env: dict[str, str] | None = None) -> Path:
    """ROS 2's log directory, by rcl's own rule: ``ROS_LOG_DIR``, else ``ROS_HOME``/log,
    else ~/.ros/log."""
    env = os.environ if env is None else env
    if env.get("ROS_LOG_DIR"):
        return Path(env["ROS_LOG_DIR"]).expanduser()
    home = Path(env["ROS_HOME"]).expanduser() if env.get("ROS_HOME") else Path.home() / ".ros"
    return home / "log"


def _profile_text(log: Path, hosts: bool) -> str:
    from xml.sax.saxutils import escape

    body = HOSTS_PROFILE.read_text() if hosts else (
        '<?xml version="1.0" encoding="UTF-8"?>\n<dds xmlns="http://www.eprosima.com">\n</dds>\n')
    section = ("  <!-- written by ei_ros.dds (docs/ros.md, \"Fast DDS's own log\"): Fast DDS's"
               " log goes to a file, not to stderr -->\n"
               "  <log>\n    <use_default>FALSE</use_default>\n    <consumer>\n"
               "      <class>FileConsumer</class>\n"
               f"      <property><name>filename</name><value>{escape(str(log))}</value></property>\n"
               "      <property><name>append</name><value>TRUE</value></property>\n"
               "    </consumer>\n  </log>\n")
    head, tail = body.rsplit("</dds>", 1)
    return head + section + "</dds>" + tail


def fastdds_profile(env: dict[str, str] | None = None, *, hosts: bool = False) -> Path | None:
    """The Fast DDS profile of our runs' processes, written once into ROS 2's log directory
    (:func:`ros_log_dir`): Fast DDS's log goes to :data:`FASTDDS_LOG` beside it, appended,
    instead of stderr, where our commands print one line for what went wrong; ``hosts``
    adds :data:`HOSTS_PROFILE`'s reliable-writer times.  None if the directory cannot be
    written (Fast DDS then logs to stderr, as by default)."""
    folder = ros_log_dir(env)
    path = folder / ("ei_fastdds_hosts.xml" if hosts else "ei_fastdds.xml")
    text = _profile_text(folder / FASTDDS_LOG, hosts)
    try:
        if path.is_file() and path.read_text() == text:
            return path
        folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}")
        tmp.write_text(text)
        os.replace(tmp, path)  # another process writing the same text at once is harmless
    except OSError:
        return None
    return path


# ------------------------------------------------- Fast DDS shared memory files

_SHM = Path("/dev/shm")


def fastdds_segments() -> set[str]:
    """Names of the Fast DDS shared-memory files in /dev/shm now."""
    try:
        return {p.name for p in _SHM.iterdir()
                if p.name.startswith(("fastdds_", "sem.fastdds_"))}
    except OSError:
        return set()


def _open_shm_files() -> set[str]:
    """/dev/shm files some live process has open or mapped (so are not ours to remove)."""
    used: set[str] = set()
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        # the open files first, then the mappings: a process starting now opens a segment,
        # maps it and closes it, so a file that is no longer open was mapped before the
        # second read (maps first could miss one opened before it and closed after it)
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                try:
                    target = os.readlink(f"/proc/{pid}/fd/{fd}")
                except OSError:
                    continue
                if target.startswith("/dev/shm/"):
                    used.add(target[9:])
        except OSError:
            pass
        try:
            with open(f"/proc/{pid}/maps") as f:
                for line in f:
                    i = line.find("/dev/shm/")
                    if i >= 0:
                        used.add(line[i + 9:].split()[0])
        except OSError:
            pass
    return used


def remove_segments(before: set[str]) -> list[str]:
    """Remove Fast DDS files that appeared since ``before`` and that no live process
    uses: what a run of ours left behind (a killed participant cannot clean up)."""
    new = fastdds_segments() - before
    if not new:
        return []
    used = _open_shm_files()
    removed = []
    for name in sorted(new - used):
        try:
            (_SHM / name).unlink()
            removed.append(name)
        except OSError:
            pass
    return removed


def remove_stale_segments() -> list[str]:
    """Remove every Fast DDS file in /dev/shm that no live process uses: what killed runs
    left (a launcher killed with SIGKILL cannot clean up; its children die with it), and
    the segments a process kept mapped until it exited.  A file in use is open or mapped
    by its user, so nobody's live graph loses one (what Fast DDS's own ``fastdds shm
    clean`` removes too); files of other users are not ours to unlink and stay."""
    return remove_segments(set())


@contextmanager
def shm_cleanup() -> Iterator[set[str]]:
    """Around one run: first the stale files earlier runs left (:func:`remove_stale_segments`),
    then, at the end of the block however it ends, the Fast DDS shared-memory files that
    appeared during it and that no live process uses."""
    remove_stale_segments()
    before = fastdds_segments()
    try:
        yield before
    finally:
        remove_segments(before)
