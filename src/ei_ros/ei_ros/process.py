"""One ROS 2 process's lifecycle, written once: signals, init, nodes, spin, ordered teardown.

Every process of the graph (a robot node or a container of them, the simulator, the
recorder, the launcher's own simulator, replay, the in-process graph of the tests) runs
inside a :class:`RosProcess`:

1. SIGINT/SIGTERM become a :class:`StopFlag` *before* rclpy is initialised (a signal
   during start-up is not lost, and rclpy's own handlers, which shut the context down
   from inside the signal, are never installed);
2. a context of its own, initialised with the process's ``--ros-args`` and domain;
3. the nodes the body adds with :meth:`RosProcess.add`, spun on one executor by
   :meth:`RosProcess.spin` until a condition, a signal or the context's shutdown;
4. teardown in order, however the body ends: the ``finish`` callbacks, the nodes
   destroyed newest first, the executor shut down, the context shut down, the signal
   handlers restored.

Executor choice (measured on the project's 2-core machine, see docs/ros.md): rclpy's
``rclpy.experimental.EventsExecutor`` dispatches several times faster than the
``SingleThreadedExecutor`` (its wait loop is C++, and it does not rebuild a wait set
of every entity on each spin), and the multi-threaded executor is the slowest of the
three under the GIL.  Two caveats, both handled here:

* in the Kilted wheels, ``EventsExecutor.spin()`` busy-loops without dispatching
  anything (observed: two container processes at 30% CPU each, no callback ever run,
  SIGTERM ignored); ``spin_until_future_complete`` works, so every process spins with
  :func:`spin_until`, a loop of those on a future a timer completes, that also checks
  for shutdown;
* it hangs when a thread other than the spinning one publishes, so all work happens
  inside callbacks (subscriptions and timers), never in a side thread.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from typing import Callable

__all__ = ["EXECUTORS", "Interrupted", "RosProcess", "StopFlag", "make_executor", "serve",
           "set_parent_death_signal", "share_sim_clock", "spin_until", "steady_clock"]

EXECUTORS = ("events", "single")


class Interrupted(Exception):
    """Raised from a signal handler by a :class:`StopFlag` made with ``raise_=True``
    (for bodies that block outside an executor, e.g. replay's timed publishing)."""


class StopFlag:
    """SIGINT/SIGTERM handlers that only set a flag, for a spin loop to check.

    Why not rclpy's own handlers: they shut the context down from the signal, and a
    callback the executor has already queued then runs against the dead context (its
    publish raises "publisher's context is invalid").  With a flag, the loop stops
    between two rounds of the spin loop, and the nodes and the context are torn down in
    order after it.  Use with ``rclpy.init(signal_handler_options=SignalHandlerOptions.NO)``.
    """

    def __init__(self, raise_: bool = False, install: bool = True) -> None:
        self.signum: int | None = None
        self.raise_ = raise_  # also raise Interrupted in the interrupted code
        self.install = install  # False: never touch the process's signal handlers
        self._old: dict[int, object] = {}

    def __enter__(self) -> "StopFlag":
        if self.install and threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handler)
        return self

    def _handler(self, signum, frame) -> None:
        self.signum = signum
        if self.raise_:
            raise Interrupted()

    def __exit__(self, *exc) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old.clear()

    @property
    def installed(self) -> bool:
        """Whether the handlers are in place (only in the main thread, when asked)."""
        return bool(self._old)

    def __bool__(self) -> bool:
        return self.signum is not None


def make_executor(kind: str = "events", context=None):
    """An executor for one process's nodes: ``events`` (default) or ``single``."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        # it calls faulthandler.enable(), which needs a real file behind sys.stderr (not so
        # under a notebook, or with stderr captured in memory): lend it the process's own
        try:
            sys.stderr.fileno()
        except (AttributeError, OSError, ValueError):
            saved, sys.stderr = sys.stderr, sys.__stderr__
            try:
                return EventsExecutor(context=context)
            finally:
                sys.stderr = saved
        return EventsExecutor(context=context)
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    raise ValueError(f"unknown executor {kind!r}; expected one of {', '.join(EXECUTORS)}")


def steady_clock():
    """A steady (wall, monotonic) clock for timers of nodes that must not follow /clock."""
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)


def share_sim_clock(nodes) -> int:
    """One ``/clock`` subscription for the nodes of a process that follow sim time.

    rclpy gives every node with ``use_sim_time`` its own subscription to ``/clock``, so
    a container of 20 robot nodes takes each clock message 20 times, each time through
    a Python callback (about 10% of a robot container's CPU in lockstep, measured with
    ``scripts/bench_ros.py --no-robot-clock``).  Here the first such node keeps its
    subscription and the clocks of the others are attached to its time source, which
    sets them all from each message; their own subscriptions are destroyed.  Every node
    still reads sim time from its own clock (``get_clock().now()``, log stamps).  The
    nodes then share the first one's ``use_sim_time``: setting it on another node at
    run time changes only whether that node's clock follows the shared time.  Returns
    how many subscriptions were removed.
    """
    owner, removed = None, 0
    for node in nodes:
        source = getattr(node, "_time_source", None)  # rclpy.node.Node's, since Foxy
        if source is None or not getattr(source, "ros_time_is_active", False):
            continue
        if owner is None:
            owner = source
            continue
        if getattr(source, "_clock_sub", None) is None:  # shared already
            continue
        source.detach_node()  # destroys its /clock subscription; the clock stays attached
        owner.attach_clock(node.get_clock())
        removed += 1
    return removed


#: how often a spin of the EventsExecutor checks its condition (seconds, steady clock)
POLL_S = 0.005


def spin_until(executor, done: Callable[[], bool], timeout: float | None = None,
               context=None, step: float = 0.1, between: Callable[[], None] | None = None) -> bool:
    """Spin ``executor`` until ``done()``; False on timeout or when the context shut down.

    ``between`` runs every ``step`` seconds or so (in this thread, outside callbacks: it
    must not publish; use it for signal flags and child-process checks).

    The EventsExecutor dispatches in its C++ loop (``spin_until_future_complete``) and
    comes back to Python only when a steady timer on one of its nodes, every
    :data:`POLL_S`, finds ``done()`` true or ``step`` over: a return to Python after
    every message (``spin_once``) cost the simulator's process a tenth of its time in
    lockstep (the loop's checks, a few microseconds, a hundred times a tick).  A signal's
    Python handler runs at that timer too, so a stop is seen within ``POLL_S``.  Other
    executors (and an executor without nodes) spin ``spin_once`` by ``spin_once``.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    end = None if timeout is None else time.monotonic() + timeout
    poll = _Poll(executor, done, end, step)
    try:
        while not done():
            if context is not None and not context.ok():
                return False
            if context is None and not rclpy.ok():
                return False
            if end is not None and time.monotonic() >= end:
                return False
            try:
                poll.spin()
            except ExternalShutdownException:
                return False
            if between is not None:
                between()
        return True
    finally:
        poll.close()


class _Poll:
    """One round of :func:`spin_until`: ``spin_until_future_complete`` on a future a
    timer completes, where the executor has that (the EventsExecutor) and a node to
    hold the timer; else ``spin_once``."""

    def __init__(self, executor, done: Callable[[], bool], end: float | None, step: float):
        self.executor, self.done, self.end, self.step = executor, done, end, step
        self.timer = self.node = self.future = None
        nodes = list(executor.get_nodes()) if hasattr(executor, "spin_until_future_complete") else []
        if nodes and type(executor).__name__ == "EventsExecutor":
            self.node = nodes[0]
            self.timer = self.node.create_timer(POLL_S, self._check, clock=steady_clock())

    def _check(self) -> None:
        now = time.monotonic()
        if self.future is not None and not self.future.done() and (
                self.done() or now >= self.round_end):
            self.future.set_result(True)

    def spin(self) -> None:
        if self.timer is None:
            self.executor.spin_once(timeout_sec=self.step)
            return
        from rclpy.task import Future

        self.round_end = time.monotonic() + self.step
        if self.end is not None:
            self.round_end = min(self.round_end, self.end)
        self.future = Future()
        # the timeout a little beyond the round: the timer ends it (a guard, should a
        # timer stop firing)
        self.executor.spin_until_future_complete(self.future, timeout_sec=self.step + 0.5)

    def close(self) -> None:
        if self.timer is not None:
            try:
                self.node.destroy_timer(self.timer)
            except Exception:  # noqa: BLE001 - a node already destroyed takes its timers
                pass
            self.timer = None


def set_parent_death_signal(sig: int = signal.SIGTERM) -> None:
    """Ask Linux to send ``sig`` to this process when its parent dies (no orphans even
    if the launcher is killed with SIGKILL).  A no-op elsewhere."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    except (OSError, AttributeError):
        pass


class RosProcess:
    """The lifecycle above as a context manager::

        with RosProcess("robot_container", args=ros_args) as proc:
            for i in ids:
                proc.add(RobotNode(i, context=proc.context))
            proc.spin("events", until=lambda: parent_gone())

    ``domain_id`` (None: ``ROS_DOMAIN_ID`` or 0) and ``args`` (the ``--ros-args`` of the
    process) go to ``rclpy.init``.  ``interrupt=True`` makes a signal raise
    :class:`Interrupted` in the body instead of only setting :attr:`stop`;
    ``handle_signals=False`` leaves the signals alone (a graph inside a test or inside
    another process's lifecycle).  ``init_env`` holds environment variables to set (None:
    remove) only while rclpy reads them at init, e.g. the discovery range.
    """

    def __init__(self, name: str, *, args: list[str] | None = None, domain_id: int | None = None,
                 executor: str = "events", interrupt: bool = False, handle_signals: bool = True,
                 init_env: dict[str, str | None] | None = None):
        self.name = name
        self.stop = StopFlag(raise_=interrupt, install=handle_signals)
        self._args, self._domain_id, self._executor_kind = args, domain_id, executor
        self._init_env = dict(init_env or {})
        self.context = None
        self.executor = None
        self.nodes: list = []
        self._finish: list[Callable[[], None]] = []

    def __enter__(self) -> "RosProcess":
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        self.stop.__enter__()
        try:
            self.context = rclpy.Context()
            saved = {k: os.environ.get(k) for k in self._init_env}
            _set_env(self._init_env)
            try:
                rclpy.init(args=self._args, context=self.context, domain_id=self._domain_id,
                           signal_handler_options=SignalHandlerOptions.NO)
            finally:
                _set_env(saved)
            self.executor = make_executor(self._executor_kind, context=self.context)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def add(self, node, finish: Callable[[], None] | None = None):
        """Adopt ``node`` (made with ``context=self.context``): spun by :meth:`spin`,
        destroyed at the end, after ``finish()`` if given.  Returns the node."""
        self.nodes.append(node)
        if finish is not None:
            self._finish.append(finish)
        self.executor.add_node(node)
        return node

    def spin(self, until: Callable[[], bool] | None = None, *, timeout: float | None = None,
             step: float = 0.1, between: Callable[[], None] | None = None) -> bool:
        """Spin every node until ``until()``, a signal, ``timeout`` or the context's
        shutdown; True when ``until()`` became true."""
        cond = until or (lambda: False)
        spin_until(self.executor, lambda: bool(self.stop) or cond(), timeout=timeout,
                   context=self.context, step=step, between=between)
        return cond()

    def __exit__(self, *exc) -> None:
        try:
            if self.stop.raise_ and self.stop.installed:
                signal.signal(signal.SIGINT, signal.SIG_IGN)  # no second interrupt mid-cleanup
            for finish in self._finish:
                finish()
            for node in reversed(self.nodes):
                node.destroy_node()
            self.nodes = []
            if self.executor is not None:
                self.executor.shutdown()
                self.executor = None
            if self.context is not None:
                self.context.try_shutdown()
        finally:
            self.stop.__exit__()


def _set_env(values: dict[str, str | None]) -> None:
    for k, v in values.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def serve(name: str, make_node: Callable[[object], object], until: Callable[[object], bool] | None = None,
          *, args: list[str] | None = None, executor: str = "single", step: float = 0.2,
          finish: Callable[[object], None] | None = None,
          refuse: tuple[type[BaseException], ...] = ()) -> tuple[object | None, bool]:
    """One node alone in its process: the body of a ``ros2 run`` entry point.

    The node is ``make_node(context)``; an exception of ``refuse`` from it (the caller's
    unusable-config error, e.g. ``ei_coordination.config.ConfigError``) is one line on
    stderr (``<name>: error: ...``).  It spins until ``until(node)``, a signal or the
    context's shutdown; then ``finish(node)`` and the teardown of :class:`RosProcess`.
    Returns (the node, or None when it could not be made; whether a signal stopped it).
    """
    with RosProcess(name, args=args, executor=executor) as proc:
        try:
            node = make_node(proc.context)
        except refuse as e:
            print(f"{name}: error: {e}", file=sys.stderr)
            return None, bool(proc.stop)
        proc.add(node, finish=None if finish is None else (lambda: finish(node)))
        proc.spin(None if until is None else (lambda: until(node)), step=step)
        return node, bool(proc.stop)
