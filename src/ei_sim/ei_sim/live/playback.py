"""Pause, resume and speed of ``replay --foxglove`` (no rclpy, no SDK: the clock only).

:class:`PlaybackClock` maps the bag's log times to wall-clock deadlines at a rate that a
viewer may change while the bag plays (Foxglove's playback controls, the built-in view's
buttons: the protocol's *playback control request*), and holds the player while paused.
Each change re-anchors the clock at the position reached, so a message's deadline after
a pause or a new speed is ``resume wall time + (its log time - position) / rate``.
Seeking is not offered (the replay reads the bag forward once).
"""

from __future__ import annotations

import threading
import time

__all__ = ["PlaybackClock", "SPEEDS", "MIN_RATE", "MAX_RATE"]

MIN_RATE, MAX_RATE = 0.01, 1000.0
SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)  # the built-in view's choices


class PlaybackClock:
    """When to play each message; ``rate``: recorded time / wall time (``--rate``)."""

    def __init__(self, rate: float = 1.0, *, paused: bool = False,
                 now=time.monotonic):
        self._now = now
        self._cond = threading.Condition()
        self.rate = _clamp(rate)
        self.paused = paused
        self.position_ns: int | None = None  # log time of the last message played
        self._anchor_wall: float | None = None
        self._anchor_log = 0
        self.changes = 0  # pause/resume/speed requests applied

    # --------------------------------------------------------------- requests

    def set(self, *, paused: bool | None = None, rate: float | None = None) -> None:
        """Apply a viewer's request (either part may be None: unchanged)."""
        with self._cond:
            self._reanchor()
            if rate is not None and rate > 0:
                self.rate = _clamp(rate)
            if paused is not None:
                self.paused = bool(paused)
            self.changes += 1
            self._cond.notify_all()

    def _reanchor(self) -> None:
        if self.position_ns is not None:
            self._anchor_wall, self._anchor_log = self._now(), self.position_ns

    # --------------------------------------------------------------- the player

    def restart(self) -> None:
        """A new pass of the bag (``--loop``): the next message is due at once."""
        with self._cond:
            self._anchor_wall, self.position_ns = None, None

    def due(self, log_ns: int) -> float:
        """The wall time at which the message logged at ``log_ns`` is due."""
        with self._cond:
            if self._anchor_wall is None:
                self._anchor_wall, self._anchor_log = self._now(), log_ns
            return self._anchor_wall + (log_ns - self._anchor_log) / 1e9 / self.rate

    def wait(self, log_ns: int, step_s: float = 0.05) -> None:
        """Block until ``log_ns`` is due (holding while paused); then it is the position."""
        while True:
            with self._cond:
                while self.paused:
                    self._cond.wait(step_s)
            left = self.due(log_ns) - self._now()
            if left <= 0 and not self.paused:
                break
            with self._cond:
                self._cond.wait(min(max(left, 0.0), step_s))
        with self._cond:
            self.position_ns = log_ns


def _clamp(rate: float) -> float:
    return min(MAX_RATE, max(MIN_RATE, float(rate)))
