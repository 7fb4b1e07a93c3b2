"""``ei-forage launch``: one trial as a ROS 2 node graph spread over several processes.

Process layout (the why is in docs/ros.md, "Executors and processes"):

* this process: the launcher and the **simulator node** on one EventsExecutor (the
  summary is computed here, so it never has to cross a process boundary), and the last
  K **robot nodes** (``--sim-robots``, by default a share of the robots: see
  :func:`default_sim_robots`), whose messages to and from the simulator never leave
  the process;
* P **robot containers** (:mod:`ei_sim.ros.container`), the other robot nodes split into
  P contiguous groups, several nodes per process on one executor, as ROS 2 component
  containers do;
* with ``--record``, the **recorder node** in its own process (``python -m
  ei_sim.ros.recorder_node``, the same entry point as ``ros2 run ei_sim recorder_node``),
  so that writing the bag overlaps with the robots' work and a crash of the run
  cannot take the bag with it.

Isolation: the run gets its own ROS domain id (a free one, chosen at random in
150-232 unless ``--domain-id``) and localhost-only discovery.  The simulator waits
until the graph is up (every topic matched, the recorder ready) before tick 0.

Shutdown, also on Ctrl-C / SIGTERM: the simulator stops, the recorder is told to
finish (SIGINT: it closes the bag), the containers get SIGTERM, anything still alive
after a grace period gets SIGKILL, and every child is reaped.  The children are in
their own sessions (a terminal's Ctrl-C reaches only the launcher, which then stops
them in order) and ask the kernel for SIGTERM should the launcher die (no orphans).

The summary printed (and ``--json``) is the one ``ei-forage sim`` prints, computed by
the same :func:`ei_sim.world.summary.summarize` from the world's deliveries and the events
the robots sent over telemetry.  In lockstep mode it equals the headless run's.
"""

from __future__ import annotations

import os
import secrets
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ei_sim.world.summary import TrialSummary
from ei_msgs_py.codecs import MAX_RUN_TOKEN
from ei_coordination.config import ConfigError, TrialConfig

__all__ = ["JoinTimeout", "LaunchError", "LaunchInterrupted", "LaunchResult", "check_record_path", "launch_trial"]

GRACE_S = 5.0  # how long a child gets to exit after being told to
MARKER_EVERY = 5  # the simulator node's default: the arena markers every 5 ticks
RECORDER_FINISH_S = 15.0  # how long the recorder gets to write the end of the run


#: the simulator's process hosts robots as if it were a container with this much more
#: room than its share: a robot there costs the graph about half what a robot in a
#: container costs (its two messages a tick never leave the process), which outweighs
#: the simulator's own work (measured, docs/benchmarks.md "Robots in the simulator's
#: process": 39 robots on 2 cores are fastest with 24 to 27 of them there)
SIM_SHARE = 1.25


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def default_processes(robots: int) -> int:
    """Robot containers by default: one per core this process may run on, but for the
    core of the simulator's process (which hosts robots too), at least one, never more
    than the robots."""
    return max(1, min(cores() - 1, robots))


def default_sim_robots(robots: int, processes: int) -> int:
    """How many of ``robots`` the simulator's process hosts beside ``processes`` robot
    containers by default: :data:`SIM_SHARE` times an even share, leaving at least one
    robot to each container."""
    if processes <= 0:
        return robots
    return max(0, min(robots - processes, int(SIM_SHARE * robots / (processes + 1) + 0.5)))


class LaunchError(RuntimeError):
    """The run could not be carried out (one line for the user); exit status 1."""


class JoinTimeout(LaunchError):
    """Robots expected from other hosts did not join in time (exit status 2)."""


class LaunchInterrupted(Exception):
    """SIGINT or SIGTERM arrived; everything was stopped and the bag closed."""


@dataclass
class LaunchResult:
    summary: TrialSummary
    wall_s: float  # tick 0 to the summary
    total_wall_s: float  # including start-up and shutdown
    ticks_per_s: float
    domain_id: int
    processes: int  # robot containers
    sim_robots: int = 0  # robot nodes in the simulator's process
    dead: list[int] = field(default_factory=list)
    late_commands: int = 0
    dropped: dict[str, int] = field(default_factory=dict)  # malformed messages, per topic
    missing_final: list[int] = field(default_factory=list)
    record: str | None = None
    child_pids: list[int] = field(default_factory=list)
    throttled_s: float = 0.0  # lockstep: wall time spent waiting for the recorder
    recording_incomplete: bool = False  # the recorder died during the trial (exit status 3)

    @property
    def real_time_factor(self) -> float:
        return self.summary.duration_s / self.wall_s if self.wall_s > 0 else 0.0


# ------------------------------------------------------------------ checks


def check_record_path(path: str) -> Path:
    """The bag path, or ConfigError when it cannot be written (checked before anything
    starts, by creating the file: root ignores permission bits, so asking is not enough)."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"recording path {path!r} is a directory; give a file name, e.g. run.mcap")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise ConfigError(f"cannot record to {path!r}: directory {str(parent)!r} does not exist")
    if not parent.is_dir():
        raise ConfigError(f"cannot record to {path!r}: {str(parent)!r} is not a directory")
    existed = p.exists()
    try:
        with open(p, "ab"):
            pass
    except OSError as e:
        raise ConfigError(f"cannot record to {path!r}: {e.strerror or e}") from None
    if not existed:
        try:
            p.unlink()
        except OSError:
            pass
    return p


# ------------------------------------------------------------------ the run


def _split(n: int, p: int) -> list[list[int]]:
    """N robot ids into p contiguous groups whose sizes differ by at most one."""
    q, r = divmod(n, p)
    out, start = [], 0
    for j in range(p):
        size = q + (1 if j < r else 0)
        out.append(list(range(start, start + size)))
        start += size
    return out


def _yaml_string(text: str) -> str:
    """A --ros-args parameter value that YAML reads back as this exact string."""
    return "'" + text.replace("'", "''") + "'"


class _Children:
    """The run's child processes: start, watch, stop in order, reap."""

    def __init__(self, env: dict[str, str]):
        self.env = env
        self.robots: list[subprocess.Popen] = []
        self.recorder: subprocess.Popen | None = None

    def start_recorder(self, cfg: TrialConfig, seed: int, path: str) -> None:
        from ei_coordination.ros.parameters import config_json

        cmd = [sys.executable, "-m", "ei_sim.ros.recorder_node", "--ros-args",
               "-p", f"path:={_yaml_string(str(path))}",
               "-p", f"config:={_yaml_string(config_json(cfg))}", "-p", f"seed:={seed}"]
        self.recorder = self._popen(cmd)

    def start_robots(self, cfg: TrialConfig, seed: int, processes: int, executor: str,
                     sim_time: bool, run_token: int, local: list[int] | None = None) -> None:
        """``local``: the ids this host runs (None: all), split over ``processes``."""
        from ei_coordination.ros.parameters import config_json

        text = config_json(cfg)
        local = list(range(cfg.robots)) if local is None else local
        groups = [[local[j] for j in g] for g in _split(len(local), processes)] if local else []
        for ids in groups:
            cmd = [sys.executable, "-m", "ei_sim.ros.container", "--ids", ",".join(map(str, ids)),
                   "--config", text, "--seed", str(seed), "--run-token", str(run_token),
                   "--executor", executor,
                   "--parent-pid", str(os.getpid()), "--sim-time" if sim_time else "--no-sim-time"]
            self.robots.append(self._popen(cmd))

    def _popen(self, cmd: list[str]) -> subprocess.Popen:
        return subprocess.Popen(cmd, env=self.env, stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, start_new_session=True)

    @property
    def all(self) -> list[subprocess.Popen]:
        return self.robots + ([self.recorder] if self.recorder is not None else [])

    def exited(self) -> list[tuple[str, int]]:
        out = []
        for j, p in enumerate(self.robots):
            if p.poll() is not None:
                out.append((f"robot process {j}", p.returncode))
        if self.recorder is not None and self.recorder.poll() is not None:
            out.append(("recorder", self.recorder.returncode))
        return out

    def wait_recorder(self, timeout: float, stop: Callable[[], bool] = lambda: False) -> bool:
        """Let the recorder finish by itself (it exits once the summary is recorded)."""
        if self.recorder is None:
            return True
        end = time.monotonic() + timeout
        while time.monotonic() < end and not stop():
            try:
                self.recorder.wait(0.1)
                return True
            except subprocess.TimeoutExpired:
                pass
        return self.recorder.poll() is not None

    def stop(self) -> None:
        """SIGINT to the recorder (closes the bag), SIGTERM to the robots; then wait,
        SIGKILL what is left, and reap everything."""
        if self.recorder is not None and self.recorder.poll() is None:
            _signal(self.recorder, signal.SIGINT)
        for p in self.robots:
            if p.poll() is None:
                _signal(p, signal.SIGTERM)
        end = time.monotonic() + GRACE_S
        for p in self.all:
            try:
                p.wait(max(0.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                _signal(p, signal.SIGKILL)
        for p in self.all:
            try:
                p.wait(GRACE_S)
            except subprocess.TimeoutExpired:  # pragma: no cover - SIGKILL does not fail
                pass


def _signal(p: subprocess.Popen, sig: int) -> None:
    try:
        p.send_signal(sig)
    except ProcessLookupError:
        pass


class _DomainCollision(LaunchError):
    """Another run picked the same domain id at the same moment."""


def launch_trial(cfg: TrialConfig, seed: int, *, domain_id: int | None = None,
                 **kwargs) -> LaunchResult:
    """Run one trial as a graph of processes; raises LaunchError / LaunchInterrupted.

    Validation of the arguments is the caller's job (see :func:`run`); this function
    assumes a valid config and a writable ``record`` path.  Keyword arguments: see
    :func:`_launch_once`.  When the domain was picked at random and another run turns
    out to share it (both picked it at the same moment), the run starts over once in a
    new domain.
    """
    try:
        return _launch_once(cfg, seed, domain_id=domain_id, **kwargs)
    except _DomainCollision as e:
        if domain_id is not None:
            raise LaunchError(str(e)) from None
        print(f"ei-forage: warning: {e}; starting over in another domain", file=sys.stderr)
        try:
            return _launch_once(cfg, seed, domain_id=None, **kwargs)
        except _DomainCollision as e2:
            raise LaunchError(str(e2)) from None


def _launch_once(cfg: TrialConfig, seed: int, *, processes: int | None = None,
                 mode: str = "lockstep", record: str | None = None, executor: str = "events",
                 domain_id: int | None = None, dead_timeout_s: float = 10.0,
                 graph_timeout_s: float = 60.0, sim_time: bool = True,
                 on_progress: Callable[[int], None] | None = None,
                 verbose: bool = False, remote_robots: list[int] | None = None,
                 peers: list[str] | None = None, join_timeout_s: float = 120.0,
                 live=None, recorder: str = "composed",
                 sim_robots: int | None = None, key: bytes | None = None) -> LaunchResult:
    """One attempt of :func:`launch_trial`.  ``verbose`` prints the stages (children
    started, graph up, trial done) on stderr.  ``remote_robots``: ids run by other hosts
    (``ei-forage robots``), waited for ``join_timeout_s`` before the simulator starts;
    discovery then reaches the subnet or exactly ``peers`` (docs/hosts.md).  ``live`` (a
    :class:`ei_sim.live.server.LiveServer`) gets every message of the run.  ``recorder``:
    with ``record``, the recorder node in a process of its own (``process``) or the bag
    made from the simulator node's messages, by a writer process they are piped to
    (``composed``, :mod:`ei_sim.ros.composed_recorder`).  ``sim_robots``: how many of this host's robots
    (the last ones) run as nodes in this process (None: :func:`default_sim_robots`);
    ``processes`` robot containers run the others.  ``key``: with ``remote_robots``, the
    hosts' shared key (None: unauthenticated, ``--insecure``; :mod:`ei_sim.auth`)."""
    from ei_ros.process import RosProcess, share_sim_clock, spin_until

    from ei_ros.dds import (DISCOVERY_VARIABLES, adopt_profile, isolated_env, network_env,
                            pick_domain_id, shm_cleanup)
    from ei_sim.ros.graph import sim_parameters
    from ei_sim.ros.sim_node import DONE, SimNode

    remote = sorted(remote_robots or [])
    local = [i for i in range(cfg.robots) if i not in set(remote)]
    if sim_robots is None:
        if not processes:
            processes = default_processes(len(local)) if local else 0
        sim_robots = default_sim_robots(len(local), processes)
    # the last ones: the simulator publishes in index order, so the containers' robots get
    # their observations first and work while it serves its own
    cut = len(local) - sim_robots
    local, mine = local[:cut], local[cut:]
    if not processes:  # one per core but the simulator's by default
        processes = default_processes(len(local)) if local else 0
    t_start = time.monotonic()
    domain = pick_domain_id() if domain_id is None else domain_id
    env = network_env(domain, peers) if remote else isolated_env(domain)
    if remote:
        adopt_profile(env)
    env.setdefault("EI_LAUNCH_ID", secrets.token_hex(8))
    run_token = secrets.randbelow(MAX_RUN_TOKEN)  # the run's messages carry it (codecs.robot)
    children = _Children(env)
    failure: str | None = None
    # the simulator's own discovery is as isolated as the children's environment
    proc = RosProcess("ei-forage launch", domain_id=domain, executor=executor,
                      init_env={k: env.get(k) for k in DISCOVERY_VARIABLES})
    # signals first, then the context; torn down in order however this ends, and the
    # shared-memory files the run's processes leave removed after that
    with shm_cleanup(), proc:
        stop = proc.stop
        try:
            composed = None
            if record is not None and recorder == "composed":
                from ei_sim.ros.composed_recorder import ComposedRecorder

                from ei_coordination.ros.parameters import config_json
                from ei_msgs_py.codecs import dt_ns

                composed = ComposedRecorder(cfg, seed, record, MARKER_EVERY, config_json(cfg),
                                            dt_ns(cfg.world.dt), env=env)
            elif record is not None:
                children.start_recorder(cfg, seed, record)
            children.start_robots(cfg, seed, processes, executor, sim_time, run_token, local)
            if mine:  # made while the containers start
                from ei_coordination.ros.robot_node import RobotNode

                from ei_sim.ros.graph import robot_parameters

                params = robot_parameters(cfg, seed, sim_time, run_token)
                share_sim_clock([proc.add(RobotNode(i, parameter_overrides=params,
                                                    context=proc.context)) for i in mine])
            host = (_join(proc, domain, cfg, seed, run_token, remote, join_timeout_s, verbose,
                          key) if remote else None)
            sim = SimNode(parameter_overrides=sim_parameters(
                cfg, seed, mode=mode, record=record is not None and composed is None,
                dead_timeout_s=dead_timeout_s,
                graph_timeout_s=graph_timeout_s, run_token=run_token), context=proc.context,
                on_progress=on_progress)
            if composed is not None:
                sim = composed.tap_node(sim)  # the bag, from what the simulator sends and gets
                try:
                    composed.wait_ready()
                except ConfigError as e:
                    raise LaunchError(str(e)) from None
            sim = proc.add(live.tap_node(sim) if live is not None else sim)  # --foxglove
            ex = proc.executor
            reported: set[str] = set()
            last_poll = [0.0]
            say = (lambda text: print(f"ei-forage: {text}", file=sys.stderr, flush=True)) \
                if verbose else (lambda text: None)
            say(f"domain {domain}: started {len(children.all)} processes "
                f"({', '.join(str(p.pid) for p in children.all)}), {len(mine)} robot nodes "
                "in this one; waiting for the graph")
            announced = [False]
            recording_lost: list[int | None] = [None]  # the recorder's exit status, if it died

            def watch() -> None:
                nonlocal failure
                if not announced[0] and sim.state != "waiting":
                    announced[0] = True
                    say(f"graph up after {time.monotonic() - t_start:.1f} s; running "
                        f"{cfg.ticks} ticks ({mode})")
                now = time.monotonic()
                if now - last_poll[0] < 0.5:
                    return
                last_poll[0] = now
                if composed is not None and composed.lost and recording_lost[0] is None:
                    recording_lost[0] = composed.proc.poll()
                    print(f"ei-forage: warning: {composed.lost}; the trial goes on unrecorded "
                          "(the bag keeps what it wrote)", file=sys.stderr)
                for who, code in children.exited():
                    if who in reported:
                        continue
                    reported.add(who)
                    if sim.state == "waiting":
                        failure = f"the {who} exited with status {code} before the trial ended"
                    elif who == "recorder":
                        # the trial goes on; the bag keeps what was written (truncated)
                        recording_lost[0] = code
                        print(f"ei-forage: warning: the recorder exited with status {code}; "
                              "the trial goes on unrecorded (the bag keeps what it wrote)",
                              file=sys.stderr)
                        sim.recorder_lost()
                    else:
                        print(f"ei-forage: warning: the {who} exited with status {code}; "
                              "its robots will be declared dead", file=sys.stderr)

            spin_until(ex, lambda: sim.finished or bool(stop) or failure is not None,
                       context=proc.context, step=0.1, between=watch)
            if stop:
                raise LaunchInterrupted()
            if failure is not None:
                raise LaunchError(failure)
            if sim.state != DONE:
                if sim.collision:
                    raise _DomainCollision(f"ROS domain {domain}: {sim.error}")
                raise LaunchError(sim.error or "the simulator stopped before the trial ended")
            say(f"trial done: {sim.world.tick} ticks in {sim.wall_s:.2f} s"
                + (f" ({sim.throttled_s:.2f} s of it waiting for the recorder)" if record else ""))
            if host is not None:
                from ei_sim.ros.hosts import linger_for_hosts

                linger_for_hosts(proc, host, "over")  # the robot hosts see the end, then exit
            if recording_lost[0] is None and not children.wait_recorder(RECORDER_FINISH_S,
                                                                         lambda: bool(stop)):
                if stop:
                    raise LaunchInterrupted()
                print("ei-forage: warning: the recorder did not finish in time; stopping it",
                      file=sys.stderr)
            if composed is not None:  # the bag finished before the result says so
                if composed.close(RECORDER_FINISH_S) != 0 and recording_lost[0] is None:
                    print(f"ei-forage: warning: {composed.lost or 'the bag writer was stopped'}",
                          file=sys.stderr)
                    recording_lost[0] = composed.proc.returncode
            result = LaunchResult(
                summary=sim.summary, wall_s=sim.wall_s, total_wall_s=0.0,
                ticks_per_s=sim.ticks_per_s, domain_id=domain, processes=processes,
                sim_robots=len(mine),
                dead=sorted(sim.dead), late_commands=sim.late_commands, dropped={**sim.dropped, **_robot_drops(sim), **_host_drops(host)},
                missing_final=sorted(sim.missing_final), record=record,
                child_pids=[p.pid for p in children.all], throttled_s=sim.throttled_s,
                recording_incomplete=recording_lost[0] is not None)
        finally:
            children.stop()
            if composed is not None:
                composed.close()
    if (record is not None and not result.recording_incomplete and children.recorder is not None
            and children.recorder.returncode not in (0, None)):
        raise LaunchError(f"the recorder failed (status {children.recorder.returncode}); "
                          f"the bag {record} may be incomplete")
    result.total_wall_s = time.monotonic() - t_start
    return result


def _robot_drops(sim) -> dict[str, int]:
    """The observations the robots dropped (their final telemetry says), as ``dropped``
    entries beside the simulator's own."""
    from ei_msgs_py import topics

    return {f"{topics.observation(i)} (at the robot)": n
            for i, n in sorted(getattr(sim, "robots_dropped", {}).items())}


def _host_drops(host) -> dict[str, int]:
    """The join requests the simulator's host dropped, by why, as ``dropped`` entries."""
    if host is None:
        return {}
    from ei_msgs_py import topics

    return {f"{topics.TRIAL_JOIN} ({why})": n for why, n in host.dropped_by_reason().items() if n}


def _join(proc, domain: int, cfg: TrialConfig, seed: int, run_token: int, remote: list[int],
          timeout_s: float, verbose: bool, key: bytes | None = None):
    """The join phase of a run with robots on other hosts: announce the trial, wait for
    every remote robot's host; JoinTimeout (one line) when some did not come."""
    from ei_sim.hosts import format_ids
    from ei_sim.ros.hosts import TrialHostNode, linger_for_hosts, wait_for_hosts

    host = proc.add(TrialHostNode(cfg, seed, run_token, remote, context=proc.context,
                                  verbose=verbose, key=key))
    if verbose:
        print(f"ei-forage: waiting up to {timeout_s:g} s for robots {format_ids(remote)} "
              "to join from other hosts", file=sys.stderr, flush=True)
    missing = wait_for_hosts(proc, host, timeout_s)
    if proc.stop:
        raise LaunchInterrupted()
    if missing:
        linger_for_hosts(proc, host, "aborted", timeout_s=1.0)
        raise JoinTimeout(f"robots {format_ids(missing)} did not join within {timeout_s:g} s "
                          f"(run `ei-forage robots --ids ... --domain-id {domain}` on "
                          "their hosts)" + (f"; {len(host.refused)} robot host(s) refused"
                                            if host.refused else "")
                          + (f"; join requests from {', '.join(host.unauthenticated_hosts)} "
                             "failed authentication (another key than this host's --key-file)"
                             if host.unauthenticated_hosts else ""))
    return host


# ------------------------------------------------------------------ the CLI
