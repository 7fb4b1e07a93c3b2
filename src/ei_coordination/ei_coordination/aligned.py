"""The aligned EI's estimate (``docs/aei.md``): what one robot infers, from its own
observation only, of the EI that its conflict event cost the robot it met.

Robot i, in conflict with robot k from tick c_j, runs its own conflict rule on k's
position as i senses it: k is *pending* at a tick when some robot i senses (i itself
included) is closer to k than ``conflict_range``; k's active interval ends, as a robot's
own method does under the paper's event rule, once k has been clear for ``clear_ticks``
ticks or ``max_coordination_s`` has passed since its (re)start; k's next event begins
when k is pending again; tracking stops when k leaves i's sensing range (the rest of the
window is passive).  The tracker is a few fields of the robot's memory record
(:data:`FIELDS`), advanced in the compiled per-robot step by :func:`track_one`; when
i's event closes, :func:`estimate` turns it into E_k with :func:`window_ei`, which the
oracle (``selectors.aei``) uses on k's true timeline too.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: the tracker's phases
IDLE, ACTIVE, PASSIVE, DONE, LOST = 0, 1, 2, 3, 4

FIELDS = [
    ("tr_other", np.int64),  # the robot tracked (k), -1 for none
    ("tr_phase", np.int64),  # IDLE, ACTIVE (k coordinating), PASSIVE, DONE (k's next event began), LOST
    ("tr_start", np.int64),  # a_k: the start of k's event in the window (i's event's start)
    ("tr_restart", np.int64),  # the last (re)start of k's manoeuvre, for the timeout
    ("tr_clear", np.int64),  # consecutive ticks k has been clear
    ("tr_end", np.int64),  # t_k: k's active end (-1: not yet)
    ("tr_next", np.int64),  # n_k: k's next event's start (-1: not in the window)
]


def arm(records: np.ndarray, i: int, other: int, tick: int) -> None:
    """Robot i's event with ``other`` begins at ``tick``: track ``other`` from here.  (At
    ``tick`` k is within ``conflict_range`` of i, so pending: its event starts here.)"""
    r = records[i:i + 1]
    r["tr_other"], r["tr_phase"] = other, ACTIVE
    r["tr_start"] = r["tr_restart"] = tick
    r["tr_clear"], r["tr_end"], r["tr_next"] = 0, -1, -1


@njit(cache=True, inline="always")
def track_one(tick, robot_offset, robot_mask, robot_ids, r, range2, clear_ticks, max_ticks, restart):
    """One tick of robot ``r``'s tracker, from its own observation row (the robots it
    senses: offsets (L, 2), mask, ids).  Mirrors ``methods.core.advance_one`` and
    ``controller.perceive_one`` for a Noise-like method that completes on clearance."""
    phase = r.tr_phase
    if (phase != ACTIVE and phase != PASSIVE) or tick <= r.tr_start:
        return
    k = r.tr_other
    kx, ky, seen = 0.0, 0.0, False
    for j in range(robot_ids.shape[0]):
        if robot_mask[j] and robot_ids[j] == k:
            kx, ky, seen = robot_offset[j, 0], robot_offset[j, 1], True
            break
    if not seen:  # out of sight: the rest of the window is passive
        if phase == ACTIVE:
            r.tr_end = tick
        r.tr_phase = LOST
        return
    pending = kx * kx + ky * ky < range2  # the observer itself is that close to k
    for j in range(robot_ids.shape[0]):
        if pending:
            break
        if robot_mask[j] and robot_ids[j] != k:
            dx, dy = robot_offset[j, 0] - kx, robot_offset[j, 1] - ky
            pending = dx * dx + dy * dy < range2
    if phase == PASSIVE:
        if pending:
            r.tr_next, r.tr_phase = tick, DONE
        return
    r.tr_clear = 0 if pending else r.tr_clear + 1
    elapsed = tick - r.tr_restart
    if (r.tr_clear >= clear_ticks or elapsed >= max_ticks) and elapsed >= 1:
        if not pending:
            r.tr_end, r.tr_phase = tick, PASSIVE
        elif restart:  # a timeout with k still pending: the manoeuvre starts again
            r.tr_restart, r.tr_clear = tick, 0
        else:  # robot.event_end = "timeout": the event ends, the next begins here
            r.tr_end, r.tr_next, r.tr_phase = tick, tick, DONE


def window_ei(start: int, end: int, nxt: int, close: int, c: float = 0.0) -> float:
    """E_k: eq. (3) on k's event clipped to the window that closes at ``close`` (ticks:
    the event's start in the window, its active end, its next event's start, -1 for not
    yet; ``c`` the fuel cost of the clipped active interval).  0 when there is none."""
    if start < 0 or start >= close:
        return 0.0
    e = close if end < 0 else min(end, close)
    n = close if nxt < 0 else min(nxt, close)
    i_active, i_passive = e - start, n - e
    total = i_active + i_passive
    return (i_active + c) / total if total > 0 else 0.0


def estimate(record, close: int) -> float:
    """E_k as robot ``record``'s tracker has it when its event closes at ``close``."""
    if int(record["tr_phase"]) == IDLE:
        return 0.0
    return window_ei(int(record["tr_start"]), int(record["tr_end"]), int(record["tr_next"]), close)
