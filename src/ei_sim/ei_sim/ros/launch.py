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

__all__ = ["JoinTimeout", "LaunchError", "LaunchInterrupted", "LaunchOptions", "LaunchResult", "check_record_path",
           "launch_trial"]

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
        """SIGINT to the recorder (closes the bag), SIGTERM to the robots (and SIGCONT, so
        that a stopped one ends too); then wait, SIGKILL what is left, and reap everything."""
        if self.recorder is not None and self.recorder.poll() is None:
            _signal(self.recorder, signal.SIGINT)
        for p in self.robots:
            if p.poll() is None:
                _signal(p, signal.SIGTERM)
                _signal(p, signal.SIGCONT)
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


class _StartOver(LaunchError):
    """The attempt failed in a way another domain may mend: another run picked the same
    domain id at the same moment, or the graph did not come up in time."""

    def __init__(self, domain: int, error: str):
        super().__init__(f"ROS domain {domain}: {error}")
        self.domain = domain


@dataclass
class LaunchOptions:
    """How :func:`launch_trial` runs its trial: every keyword argument but ``domain_id``.

    ``processes`` robot containers run this host's robots but the last ``sim_robots``,
    which run as nodes in this process (None: :func:`default_processes`,
    :func:`default_sim_robots`).  ``verbose`` prints the stages (children started, graph
    up, trial done) on stderr.  ``remote_robots``: ids run by other hosts (``ei-forage
    robots``), waited for ``join_timeout_s`` before the simulator starts; discovery then
    reaches the subnet or exactly ``peers`` (docs/hosts.md).  ``live`` (a
    :class:`ei_sim.live.server.LiveServer`) gets every message of the run.  ``recorder``:
    with ``record``, the recorder node in a process of its own (``process``) or the bag
    made from the simulator node's messages, by a writer process they are piped to
    (``composed``, :mod:`ei_sim.ros.composed_recorder`).  ``key``: with
    ``remote_robots``, the hosts' shared key (None: unauthenticated, ``--insecure``;
    :mod:`ei_sim.auth`)."""

    processes: int | None = None
    mode: str = "lockstep"
    record: str | None = None
    executor: str = "events"
    dead_timeout_s: float = 10.0
    graph_timeout_s: float = 60.0
    sim_time: bool = True
    on_progress: Callable[[int], None] | None = None
    verbose: bool = False
    remote_robots: list[int] | None = None
    peers: list[str] | None = None
    join_timeout_s: float = 120.0
    live: object = None
    recorder: str = "composed"
    sim_robots: int | None = None
    key: bytes | None = None


def launch_trial(cfg: TrialConfig, seed: int, *, domain_id: int | None = None,
                 **kwargs) -> LaunchResult:
    """Run one trial as a graph of processes; raises LaunchError / LaunchInterrupted.

    Validation of the arguments is the caller's job (see :func:`run`); this function
    assumes a valid config and a writable ``record`` path.  Keyword arguments: the
    fields of :class:`LaunchOptions`.  When the domain was picked at random and another
    run turns out to share it (both picked it at the same moment), or when its graph does
    not come up within ``graph_timeout_s``, the run starts over once in a new domain, with
    new processes (docs/ros.md, "Starting over in another domain").
    """
    opts = LaunchOptions(**kwargs)
    try:
        return _Launch(cfg, seed, opts, domain_id).run()
    except _StartOver as e:
        if domain_id is not None:
            raise LaunchError(str(e)) from None
        print(f"ei-forage: warning: {e}; starting over in another domain", file=sys.stderr,
              flush=True)
        from ei_ros.dds import pick_domain_id

        try:
            return _Launch(cfg, seed, opts, pick_domain_id(avoid=(e.domain,))).run()
        except _StartOver as e2:
            raise LaunchError(str(e2)) from None


def _placement(robots: int, remote: list[int], processes: int | None,
               sim_robots: int | None) -> tuple[list[int], list[int], int]:
    """Where this host's robots run: (the ids the robot containers run, the ids this
    process runs, the number of containers)."""
    local = [i for i in range(robots) if i not in set(remote)]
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
    return local, mine, processes


def _warn(text: str) -> None:
    print(f"ei-forage: warning: {text}", file=sys.stderr)


class _Launch:
    """One attempt of :func:`launch_trial`: what it started (children, nodes, the
    recorder) and what it has seen of them while the trial runs."""

    def __init__(self, cfg: TrialConfig, seed: int, opts: LaunchOptions, domain_id: int | None):
        from ei_ros.process import RosProcess

        from ei_ros.dds import (DISCOVERY_VARIABLES, adopt_profile, isolated_env, network_env,
                                pick_domain_id)

        self.cfg, self.seed, self.opts = cfg, seed, opts
        self.remote = sorted(opts.remote_robots or [])
        self.local, self.mine, self.processes = _placement(cfg.robots, self.remote,
                                                           opts.processes, opts.sim_robots)
        self.t_start = time.monotonic()
        self.domain = pick_domain_id() if domain_id is None else domain_id
        env = network_env(self.domain, opts.peers) if self.remote else isolated_env(self.domain)
        adopt_profile(env)  # this process's participant too: Fast DDS's log off stderr
        env.setdefault("EI_LAUNCH_ID", secrets.token_hex(8))
        self.env = env
        self.run_token = secrets.randbelow(MAX_RUN_TOKEN)  # the run's messages carry it (codecs.robot)
        self.children = _Children(env)
        # the simulator's own discovery is as isolated as the children's environment
        self.proc = RosProcess("ei-forage launch", domain_id=self.domain, executor=opts.executor,
                               init_env={k: env.get(k) for k in DISCOVERY_VARIABLES})
        self.composed = None  # the composed recorder's pipe to its bag writer
        self.host = None  # the trial's host node, with remote robots
        self.sim = None  # the simulator node (tapped by the recorder and the live server)
        # what watching the run has seen
        self.failure: str | None = None  # why the trial cannot go on
        self.reported: set[str] = set()  # the children whose exit was reported
        self.last_poll = 0.0
        self.announced = False  # "graph up" said
        self.recording_lost = False  # the recorder or bag writer died: the bag is cut short

    def say(self, text: str) -> None:
        if self.opts.verbose:
            print(f"ei-forage: {text}", file=sys.stderr, flush=True)

    def run(self) -> LaunchResult:
        from ei_ros.dds import shm_cleanup

        # signals first, then the context; torn down in order however this ends, and the
        # shared-memory files the run's processes leave removed after that
        with shm_cleanup(), self.proc:
            try:
                self._start()
                self._run_trial()
                self._finish()
                result = self._result()
            finally:
                self.children.stop()
                if self.composed is not None:
                    self.composed.close()
        rec = self.children.recorder
        if (self.opts.record is not None and not result.recording_incomplete and rec is not None
                and rec.returncode not in (0, None)):
            raise LaunchError(f"the recorder failed (status {rec.returncode}); "
                              f"the bag {self.opts.record} may be incomplete")
        result.total_wall_s = time.monotonic() - self.t_start
        return result

    # -- the stages ------------------------------------------------------------------
    def _start(self) -> None:
        """The recorder, the robot containers, this process's robot nodes, the join of
        the remote robots' hosts, and the simulator node."""
        cfg, seed, opts, proc = self.cfg, self.seed, self.opts, self.proc
        if opts.record is not None and opts.recorder == "composed":
            self.composed = _composed_recorder(cfg, seed, opts.record, self.env)
        elif opts.record is not None:
            self.children.start_recorder(cfg, seed, opts.record)
        self.children.start_robots(cfg, seed, self.processes, opts.executor, opts.sim_time,
                                   self.run_token, self.local)
        if self.mine:  # made while the containers start
            self._add_robot_nodes()
        if self.remote:
            self.host = _join(proc, self.domain, cfg, seed, self.run_token, self.remote,
                              opts.join_timeout_s, opts.verbose, opts.key)
        self.sim = self._add_sim_node()
        self.say(f"domain {self.domain}: started {len(self.children.all)} processes "
                 f"({', '.join(str(p.pid) for p in self.children.all)}), {len(self.mine)} robot "
                 "nodes in this one; waiting for the graph")

    def _add_robot_nodes(self) -> None:
        from ei_ros.process import share_sim_clock
        from ei_coordination.ros.robot_node import RobotNode

        from ei_sim.ros.graph import robot_parameters

        proc = self.proc
        params = robot_parameters(self.cfg, self.seed, self.opts.sim_time, self.run_token)
        share_sim_clock([proc.add(RobotNode(i, parameter_overrides=params,
                                            context=proc.context)) for i in self.mine])

    def _add_sim_node(self):
        from ei_sim.ros.graph import sim_parameters
        from ei_sim.ros.sim_node import SimNode

        opts, composed = self.opts, self.composed
        sim = SimNode(parameter_overrides=sim_parameters(
            self.cfg, self.seed, mode=opts.mode,
            record=opts.record is not None and composed is None,
            dead_timeout_s=opts.dead_timeout_s, graph_timeout_s=opts.graph_timeout_s,
            run_token=self.run_token), context=self.proc.context, on_progress=opts.on_progress)
        if composed is not None:
            sim = composed.tap_node(sim)  # the bag, from what the simulator sends and gets
            try:
                composed.wait_ready()
            except ConfigError as e:
                raise LaunchError(str(e)) from None
        live = opts.live
        return self.proc.add(live.tap_node(sim) if live is not None else sim)  # --foxglove

    def _run_trial(self) -> None:
        """Spin until the simulator is done; raises when it cannot be."""
        from ei_ros.process import spin_until

        from ei_sim.ros.sim_node import DONE

        proc, sim = self.proc, self.sim
        spin_until(proc.executor, lambda: sim.finished or bool(proc.stop) or self.failure is not None,
                   context=proc.context, step=0.1, between=self._watch)
        if proc.stop:
            raise LaunchInterrupted()
        if self.failure is not None:
            raise LaunchError(self.failure)
        if sim.state != DONE:
            if sim.collision or sim.never_up:
                raise _StartOver(self.domain, sim.error)
            raise LaunchError(sim.error or "the simulator stopped before the trial ended")
        self.say(f"trial done: {sim.world.tick} ticks in {sim.wall_s:.2f} s"
                 + (f" ({sim.throttled_s:.2f} s of it waiting for the recorder)"
                    if self.opts.record else ""))

    def _watch(self) -> None:
        """Between spins: say when the graph is up; twice a second, look at the bag
        writer and the children."""
        if not self.announced and self.sim.state in ("running", "finishing", "done"):
            self.announced = True
            self.say(f"graph up after {time.monotonic() - self.t_start:.1f} s; running "
                     f"{self.cfg.ticks} ticks ({self.opts.mode})")
        now = time.monotonic()
        if now - self.last_poll < 0.5:
            return
        self.last_poll = now
        composed = self.composed
        if composed is not None and composed.lost and not self.recording_lost:
            self.recording_lost = True
            _warn(f"{composed.lost}; the trial goes on unrecorded (the bag keeps what it wrote)")
        for who, code in self.children.exited():
            if who not in self.reported:
                self.reported.add(who)
                self._child_exited(who, code)

    def _child_exited(self, who: str, code: int) -> None:
        """Before the trial, any child's exit fails the run; during it, the recorder's
        leaves the trial unrecorded, a container's leaves its robots to be declared dead."""
        if self.sim.state == "waiting":
            self.failure = f"the {who} exited with status {code} before the trial ended"
        elif who == "recorder":
            # the trial goes on; the bag keeps what was written (truncated)
            self.recording_lost = True
            _warn(f"the recorder exited with status {code}; the trial goes on unrecorded "
                  "(the bag keeps what it wrote)")
            self.sim.recorder_lost()
        else:
            _warn(f"the {who} exited with status {code}; its robots will be declared dead")

    def _finish(self) -> None:
        """The end seen by the robot hosts; the bag finished before the result says so."""
        if self.host is not None:
            from ei_sim.ros.hosts import linger_for_hosts

            linger_for_hosts(self.proc, self.host, "over")  # the robot hosts see the end, then exit
        stop = self.proc.stop
        if not self.recording_lost and not self.children.wait_recorder(RECORDER_FINISH_S,
                                                                       lambda: bool(stop)):
            if stop:
                raise LaunchInterrupted()
            _warn("the recorder did not finish in time; stopping it")
        composed = self.composed
        if composed is not None:
            if composed.close(RECORDER_FINISH_S) != 0 and not self.recording_lost:
                _warn(composed.lost or "the bag writer was stopped")
                self.recording_lost = True

    def _result(self) -> LaunchResult:
        sim = self.sim
        return LaunchResult(
            summary=sim.summary, wall_s=sim.wall_s, total_wall_s=0.0,
            ticks_per_s=sim.ticks_per_s, domain_id=self.domain, processes=self.processes,
            sim_robots=len(self.mine), dead=sorted(sim.dead), late_commands=sim.late_commands,
            dropped={**sim.dropped, **_robot_drops(sim), **_host_drops(self.host)},
            missing_final=sorted(sim.missing_final), record=self.opts.record,
            child_pids=[p.pid for p in self.children.all], throttled_s=sim.throttled_s,
            recording_incomplete=self.recording_lost)


def _composed_recorder(cfg: TrialConfig, seed: int, record: str, env: dict[str, str]):
    """The bag writer the simulator node's messages are piped to (``recorder="composed"``)."""
    from ei_coordination.ros.parameters import config_json
    from ei_msgs_py.codecs import dt_ns

    from ei_sim.ros.composed_recorder import ComposedRecorder

    return ComposedRecorder(cfg, seed, record, MARKER_EVERY, config_json(cfg),
                            dt_ns(cfg.world.dt), env=env)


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
