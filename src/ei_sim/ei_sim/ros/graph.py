"""Shared wiring of the ROS 2 graph: executors, spinning, isolation, child processes.

Executor choice (measured on the project's 2-core machine, see docs/ros.md): rclpy's
``rclpy.experimental.EventsExecutor`` dispatches several times faster than the
``SingleThreadedExecutor`` (its wait loop is C++, and it does not rebuild a wait set
of every entity on each spin), and the multi-threaded executor is the slowest of the
three under the GIL.  Two caveats, both handled here:

* in the Kilted wheels, ``EventsExecutor.spin()`` busy-loops without dispatching
  anything (observed: two container processes at 30% CPU each, no callback ever run,
  SIGTERM ignored); ``spin_once(timeout)`` works, so every process spins with
  :func:`spin_until`, a loop of ``spin_once`` calls that also checks for shutdown;
* it hangs when a thread other than the spinning one publishes, so all work happens
  inside callbacks (subscriptions and timers), never in a side thread.

Isolation: each run gets its own ``ROS_DOMAIN_ID`` (a free one, chosen at random)
and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, so that concurrent runs and other
developers' graphs never see each other.
"""

from __future__ import annotations

import ctypes
import os
import random
import signal
import time
from pathlib import Path
from typing import Callable

__all__ = ["DOMAIN_RANGE", "EXECUTORS", "domain_in_use", "fastdds_segments", "isolated_env",
           "make_executor", "pick_domain_id", "remove_segments", "set_parent_death_signal",
           "spin_until", "steady_clock"]

EXECUTORS = ("events", "single")
DOMAIN_RANGE = (150, 232)  # launcher runs; 0-101 default/common, 100-140 kept for developers


def make_executor(kind: str = "events", context=None):
    """An executor for one process's nodes: ``events`` (default) or ``single``."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    raise ValueError(f"unknown executor {kind!r}; expected one of {', '.join(EXECUTORS)}")


def steady_clock():
    """A steady (wall, monotonic) clock for timers of nodes that must not follow /clock."""
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)


def spin_until(executor, done: Callable[[], bool], timeout: float | None = None,
               context=None, step: float = 0.1, between: Callable[[], None] | None = None) -> bool:
    """Spin ``executor`` until ``done()``; False on timeout or when the context shut down.

    ``between`` runs after every ``spin_once`` (in this thread, outside callbacks: it
    must not publish; use it for signal flags and child-process checks).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    end = None if timeout is None else time.monotonic() + timeout
    while not done():
        if context is not None and not context.ok():
            return False
        if context is None and not rclpy.ok():
            return False
        if end is not None and time.monotonic() >= end:
            return False
        try:
            executor.spin_once(timeout_sec=step)
        except ExternalShutdownException:
            return False
        if between is not None:
            between()
    return True


# ------------------------------------------------------------------ isolation


def _bound_udp_ports() -> set[int]:
    ports = set()
    for name in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            lines = Path(name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            parts = line.split()
            if len(parts) > 1:
                ports.add(int(parts[1].rsplit(":", 1)[1], 16))
    return ports


def domain_in_use(domain_id: int, bound: set[int] | None = None) -> bool:
    """True if a DDS participant on this machine has a port of ``domain_id`` open
    (RTPS ports are 7400 + 250 * domain + offsets below 250)."""
    bound = _bound_udp_ports() if bound is None else bound
    base = 7400 + 250 * domain_id
    return any(base <= p < base + 250 for p in bound)


def pick_domain_id(lo: int = DOMAIN_RANGE[0], hi: int = DOMAIN_RANGE[1],
                   rng: random.Random | None = None) -> int:
    """A random domain id in [lo, hi] that no participant on this machine uses."""
    rng = rng or random.SystemRandom()
    bound = _bound_udp_ports()
    candidates = [d for d in range(lo, hi + 1) if not domain_in_use(d, bound)]
    if not candidates:
        raise RuntimeError(f"no free ROS domain id in [{lo}, {hi}]")
    return rng.choice(candidates)


def isolated_env(domain_id: int, base: dict[str, str] | None = None) -> dict[str, str]:
    """An environment for a child process of a run isolated in ``domain_id``."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated; conflicts with the range setting
    return env


def set_parent_death_signal(sig: int = signal.SIGTERM) -> None:
    """Ask Linux to send ``sig`` to this process when its parent dies (no orphans even
    if the launcher is killed with SIGKILL).  A no-op elsewhere."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    except (OSError, AttributeError):
        pass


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
        try:
            with open(f"/proc/{pid}/maps") as f:
                for line in f:
                    i = line.find("/dev/shm/")
                    if i >= 0:
                        used.add(line[i + 9:].split()[0])
        except OSError:
            pass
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


# ------------------------------------------------------------- one process


def sim_parameters(cfg, seed: int, *, mode: str = "lockstep", record: bool = False,
                   dead_timeout_s: float = 10.0, graph_timeout_s: float = 60.0,
                   marker_every: int = 5) -> list:
    from rclpy.parameter import Parameter

    from ei_coordination.ros.robot_node import trial_parameters

    return trial_parameters(cfg, seed) + [
        Parameter("mode", value=mode), Parameter("wait_for_recorder", value=bool(record)),
        Parameter("dead_timeout_s", value=float(dead_timeout_s)),
        Parameter("final_timeout_s", value=float(dead_timeout_s)),
        Parameter("graph_timeout_s", value=float(graph_timeout_s)),
        Parameter("marker_every", value=int(marker_every))]


def recorder_parameters(cfg, seed: int, path: str, marker_every: int = 5) -> list:
    from rclpy.parameter import Parameter

    from ei_coordination.ros.robot_node import trial_parameters

    return trial_parameters(cfg, seed) + [Parameter("path", value=str(path)),
                                          Parameter("marker_every", value=int(marker_every))]


def robot_parameters(cfg, seed: int, sim_time: bool = True) -> list:
    from rclpy.parameter import Parameter

    from ei_coordination.ros.robot_node import trial_parameters

    return trial_parameters(cfg, seed) + [Parameter("use_sim_time", value=bool(sim_time))]


class InProcessRun:
    """Simulator, robots and (optionally) the recorder as nodes of one process, on one
    executor: the composition the integration tests use.  Use as a context manager;
    :meth:`run` spins until the trial is done (and the bag closed)."""

    def __init__(self, cfg, seed: int, *, mode: str = "lockstep", record: str | None = None,
                 executor: str = "events", domain_id: int | None = None, sim_time: bool = True,
                 dead_timeout_s: float = 10.0, robot_ids=None):
        import rclpy

        from ei_coordination.ros.robot_node import RobotNode

        from ei_sim.ros.recorder_node import RecorderNode
        from ei_sim.ros.sim_node import SimNode

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.nodes = []
        try:
            self.sim = SimNode(parameter_overrides=sim_parameters(
                cfg, seed, mode=mode, record=record is not None, dead_timeout_s=dead_timeout_s),
                context=self.context)
            self.nodes.append(self.sim)
            ids = range(cfg.robots) if robot_ids is None else robot_ids
            self.robots = [RobotNode(i, parameter_overrides=robot_parameters(cfg, seed, sim_time),
                                     context=self.context) for i in ids]
            self.nodes += self.robots
            self.recorder = None
            if record is not None:
                self.recorder = RecorderNode(parameter_overrides=recorder_parameters(cfg, seed, record),
                                             context=self.context)
                self.nodes.append(self.recorder)
            self.executor = make_executor(executor, context=self.context)
            for node in self.nodes:
                self.executor.add_node(node)
        except BaseException:
            self.close()
            raise

    def run(self, timeout: float | None = None) -> bool:
        def done() -> bool:
            return self.sim.finished and (self.recorder is None or self.recorder.done)

        return spin_until(self.executor, done, timeout=timeout, context=self.context, step=0.05)

    def close(self) -> None:
        if getattr(self, "recorder", None) is not None:
            self.recorder.close()
        for node in self.nodes:
            node.destroy_node()
        self.nodes = []
        if getattr(self, "executor", None) is not None:
            self.executor.shutdown()
            self.executor = None
        self.context.try_shutdown()

    def __enter__(self) -> "InProcessRun":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
