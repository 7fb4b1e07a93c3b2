"""When the simulator steps its world: the tick schedule of a trial run over messages, as a
pure state machine (no DDS, no clock: time comes in as an argument).

The simulator node only wires it: it feeds in what happened (the graph came up, robot i
answered this tick, the recorder wrote up to tick k, a robot's final telemetry came, a
watchdog tick with the time now) and carries out what the schedule asks through a
:class:`Driver` (step the world, publish a tick's observations, declare a robot dead,
complete the trial, warn).  ``tests/test_schedule.py`` drives it with a fake driver.

Phases (:class:`Phase`): ``WAITING`` for the graph (every topic matched, the recorder
ready), ``RUNNING`` ticks, ``FINISHING`` (the final observation is out; waiting for every
robot's final telemetry), then ``DONE`` or ``FAILED``.

* **Lockstep**: a tick's observations go out, the world steps when every live robot
  answered that tick; a robot that does not answer within ``dead_timeout_s`` is
  declared dead (zero commands from then on) and the world steps without it.
* **Realtime**: the world steps on a timer at the control rate with whatever commands
  arrived.
* **Recorder back-pressure** (lockstep with a recorder): the schedule never runs more
  than ``record_window`` ticks ahead of what the recorder reported written; it waits
  (``throttled``) until it catches up, or goes on without it after ``dead_timeout_s``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol

__all__ = ["Driver", "Phase", "TickSchedule"]


class Phase(str, Enum):
    WAITING = "waiting"
    RUNNING = "running"
    FINISHING = "finishing"
    DONE = "done"
    FAILED = "failed"


class Driver(Protocol):
    """What the schedule asks its simulator to do."""

    def step(self) -> int:
        """Step the world with the commands received; return the new tick."""

    def publish(self, final: bool, live: list[int]) -> None:
        """Publish the current tick's observations to the ``live`` robots."""

    def declare_dead(self, robot: int) -> None:
        """From now on ``robot`` gets zero commands."""

    def complete(self) -> None:
        """The trial is over: summarize and publish."""

    def warn(self, message: str) -> None: ...

    def failed(self, message: str) -> None:
        """The run failed (the schedule's ``error`` says why)."""

    def start_realtime(self) -> None:
        """Start stepping on a timer at the control rate (realtime mode)."""

    def stop_realtime(self) -> None: ...


@dataclass
class TickSchedule:
    robots: int
    ticks: int
    lockstep: bool
    driver: Driver
    dead_timeout_s: float
    final_timeout_s: float
    graph_timeout_s: float
    record_window: int = 0  # 0: no recorder back-pressure
    created: float = 0.0  # when the node was made (the graph timeout counts from it)

    phase: Phase = Phase.WAITING
    tick: int = 0
    error: str | None = None
    collision: bool = False  # failed because another run shares the domain
    never_up: bool = False  # failed because the graph did not come up in time
    dead: set[int] = field(default_factory=set)
    missing_final: set[int] = field(default_factory=set)  # gave no final telemetry in time
    recorder_tick: int = -1  # the last tick the recorder reported written
    throttled_s: float = 0.0  # wall time spent waiting for the recorder
    started: float = 0.0
    pending: set[int] = field(default_factory=set)  # lockstep: who has not answered this tick
    final_pending: set[int] = field(default_factory=set)
    throttled_since: float | None = None
    tick_wall: float = 0.0  # when the current tick's observations went out

    @property
    def finished(self) -> bool:
        return self.phase in (Phase.DONE, Phase.FAILED)

    def live(self) -> list[int]:
        return [i for i in range(self.robots) if i not in self.dead]

    # ------------------------------------------------------------------ inputs

    def watch(self, now: float, *, graph_up: bool = False, other_graph: str = "",
              graph_status: str = "", stalled: bool = False) -> None:
        """The watchdog, a few times a second: start, fail, declare robots dead, give up
        waiting for the recorder or for final telemetry.  ``stalled``: the caller's own
        process did not run for a while (its watch came late); robots are not judged
        this time, since the answers of robots in that process (``launch
        --sim-robots``) may be waiting behind this very call."""
        if self.phase is Phase.WAITING:
            if other_graph:
                self._fail(f"another run shares this ROS domain ({other_graph}); "
                           "each run needs a domain of its own", collision=True)
            elif graph_up:
                self._start(now)
            elif now - self.created > self.graph_timeout_s:
                self._fail(f"the graph did not come up within {self.graph_timeout_s:g} s "
                           f"({graph_status})", never_up=True)
        elif self.phase is Phase.RUNNING and other_graph:
            # discovered only after both graphs were up: the two runs would now cross-talk
            self._fail(f"another run appeared in this ROS domain ({other_graph}); "
                       "each run needs a domain of its own", collision=True)
        elif self.phase is Phase.RUNNING and self.throttled_since is not None:
            if now - self.throttled_since > self.dead_timeout_s:
                self.driver.warn(f"the recorder reported nothing for {self.dead_timeout_s:g} s; "
                                 "running on without waiting for it (the bag may miss messages)")
                self.record_window = 0
                self._resume(now)
        elif stalled and self.phase in (Phase.RUNNING, Phase.FINISHING):
            return
        elif self.phase is Phase.RUNNING and self.lockstep:
            if self.pending and now - self.tick_wall > self.dead_timeout_s:
                for i in sorted(self.pending):
                    self.dead.add(i)
                    self.driver.declare_dead(i)
                self.pending.clear()
                self._advance(now)
            while (self.phase is Phase.RUNNING and not self.pending
                   and self.throttled_since is None):  # every robot is dead
                self._advance(now)
        elif self.phase is Phase.FINISHING:
            if now - self.tick_wall > self.final_timeout_s:
                self.missing_final = set(self.final_pending)
                self.driver.warn(
                    f"no final telemetry from robots {sorted(self.missing_final)} within "
                    f"{self.final_timeout_s:g} s; their last events are missing from the summary")
                self.final_pending.clear()
                self._complete()

    def accepts_command(self, robot: int) -> bool:
        """Whether a command of ``robot`` for the current tick is taken now."""
        return self.phase is Phase.RUNNING and robot not in self.dead

    def answered(self, robot: int, now: float) -> None:
        """``robot``'s command for the current tick was taken (lockstep: the world steps
        when the last live robot answered)."""
        if self.lockstep:
            self.pending.discard(robot)
            if not self.pending:
                self._advance(now)

    def realtime_step(self, now: float) -> None:
        if self.phase is Phase.RUNNING:
            self._advance(now)

    def final_received(self, robot: int) -> None:
        self.final_pending.discard(robot)
        if self.phase is Phase.FINISHING and not self.final_pending:
            self._complete()

    def recorder_progress(self, tick: int, now: float) -> None:
        self.recorder_tick = tick
        if self.throttled_since is not None and tick >= self.tick - self.record_window:
            self._resume(now)

    def recorder_lost(self, now: float) -> None:
        """The recorder died: stop pacing the run by it."""
        self.record_window = 0
        if self.throttled_since is not None:
            self._resume(now)

    # ---------------------------------------------------------------- the steps

    def _start(self, now: float) -> None:
        self.phase = Phase.RUNNING
        self.started = now
        self._publish(now)
        if not self.lockstep:
            self.driver.start_realtime()

    def _publish(self, now: float, final: bool = False) -> None:
        live = self.live()
        if final:
            self.final_pending = set(live)
        else:
            self.pending = set(live) if self.lockstep else set()
        self.tick_wall = now
        self.driver.publish(final, live)

    def _advance(self, now: float) -> None:
        self.tick = self.driver.step()
        if self.tick >= self.ticks:
            self.driver.stop_realtime()
            self.phase = Phase.FINISHING
            self._publish(now, final=True)
            if not self.final_pending:
                self._complete()
        elif (self.record_window and self.lockstep
              and self.recorder_tick < self.tick - self.record_window):
            self.throttled_since = now  # resumed by the recorder's progress
        else:
            self._publish(now)

    def _resume(self, now: float) -> None:
        self.throttled_s += now - self.throttled_since
        self.throttled_since = None
        if self.phase is Phase.RUNNING:
            self._publish(now)

    def _complete(self) -> None:
        if self.phase is Phase.DONE:
            return
        self.driver.complete()
        self.phase = Phase.DONE

    def _fail(self, message: str, collision: bool = False, never_up: bool = False) -> None:
        self.error = message
        self.collision, self.never_up = collision, never_up
        self.phase = Phase.FAILED
        self.driver.failed(message)
