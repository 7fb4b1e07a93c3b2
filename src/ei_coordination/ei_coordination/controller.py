"""One robot's decision, ``observation -> command``, written over a batch of robots.

This is the single code path of both runners: the headless runner passes all N
robots at once, the ROS 2 robot node a batch of one.  Per tick:

1. ``perceive_one`` (compiled), robot by robot from its own observation row: the
   wander timer (``fsm.wander_one``), the task state and its command
   (``fsm.task_one``), the nearest pending collision (``detector.detect_one``) and the
   running method's progress (``methods.advance_one``; a method that completes ends
   there, and the robot's memory keeps where its active interval ended).
   ``Controller.step`` runs it over an :class:`Observation` batch; the headless runner
   calls it from a kernel that senses each robot's row in place (``ei_sim.world.runner``),
   the same function on the same numbers;
2. Python, only where a conflict begins (``Controller.handle_events``): the robot
   closes its previous event (its EI is now known and the selector learns from it),
   chooses a method and begins it;
3. ``methods.command_kernel`` (compiled, ``Controller.command``): the commands, the
   method's where coordinating, the task's elsewhere.

All randomness is read from each robot's own stream (``rng.UniformStreams``) in a
fixed order, so a robot's numbers do not depend on which batch it runs in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ei_msgs_py.codecs.robot import (OBS_CARRYING, OBS_FUEL, OBS_HEAD, OBS_HOME, OBS_POSE,
                                     OBS_TICK)
from ei_msgs_py.records import NO_METHOD, Command, ConflictEvent, Method, Observation
from numba import njit

from ei_coordination import aligned, fsm
from ei_coordination.methods import core as methods
from ei_coordination.config import ConfigError, TrialConfig
from ei_coordination.detector import DetectParams, detect_one
from ei_coordination.aligned import track_one
from ei_coordination.ei import Timeline
from ei_coordination.fsm import TaskParams, control_one, task_one, wander_one
from ei_coordination.methods.core import (
    CoordinationState,
    MethodParams,
    advance_one,
    begin,
    command_kernel,
    end_one,
)
from ei_coordination.params import as_record
from ei_coordination.rng import UniformStreams
from ei_coordination.selectors import Selector, make_selector
from ei_coordination.selectors import get as selector_spec

# numbers a robot may read inside the compiled kernels in one tick: two in perceive_one
# (wander heading and timer), one in command_kernel (Noise)
KERNEL_DRAWS = 3


@dataclass
class Perception:
    """What ``perceive`` found this tick, per robot of the batch: the task's state,
    target heading and command, the pending collision, and the index list of the robots
    who begin a conflict (``starts``: Python chooses their methods, then their commands
    are computed).  Allocated once per batch and overwritten every tick."""

    state: np.ndarray
    target: np.ndarray
    v: np.ndarray  # the command straight at the target (what a method steers from)
    w: np.ndarray
    cs_v: np.ndarray  # the task's control system's command (forage: round obstacles)
    cs_w: np.ndarray
    conflict_with: np.ndarray
    conflict_offset: np.ndarray
    starts: np.ndarray

    @classmethod
    def empty(cls, n: int) -> "Perception":
        return cls(state=np.zeros(n, dtype=np.int64), target=np.zeros(n), v=np.zeros(n),
                   w=np.zeros(n), cs_v=np.zeros(n), cs_w=np.zeros(n), conflict_with=np.full(n, -1, dtype=np.int64),
                   conflict_offset=np.zeros((n, 2)), starts=np.zeros(n, dtype=np.int64))

    @property
    def arrays(self) -> tuple:
        """The fields as one compiled-code argument, in :data:`PERCEPTION_ARRAYS` order;
        the kernels index it with the ``P_*`` constants."""
        return tuple(getattr(self, f) for f in PERCEPTION_ARRAYS)


#: the fields of :attr:`Perception.arrays`, in order, and their indices there
PERCEPTION_ARRAYS = ("state", "target", "v", "w", "cs_v", "cs_w", "conflict_with",
                     "conflict_offset", "starts")
P_STATE, P_TARGET, P_V, P_W, P_CSV, P_CSW, P_WITH, P_OFFSET, P_STARTS = (
    PERCEPTION_ARRAYS.index(f) for f in ("state", "target", "v", "w", "cs_v", "cs_w",
                                         "conflict_with", "conflict_offset", "starts"))
#: the kernels' constants (:attr:`Controller.params`), in order
K_TASK, K_DETECT, K_METHOD = 0, 1, 2


# One robot's memory, as one record: the wander timer (``fsm``), the coordination
# state (``methods``) and the aligned EI's tracker of the robot met (``aligned``).  The
# compiled per-robot code takes a robot's record, ``records[i]``, and reads and writes its
# fields in place: a record is plain memory to numba, where each array passed around costs an atomic reference count wherever its last use is conditional.
MEMORY = np.dtype(fsm.FIELDS + methods.FIELDS + aligned.FIELDS, align=True)


@dataclass
class RobotBatch:
    """Everything the robots of a batch remember, and nothing about other robots."""

    ids: np.ndarray
    streams: UniformStreams
    selectors: list[Selector]
    timelines: list[Timeline]
    records: np.ndarray  # (B,) of MEMORY
    coord: CoordinationState  # views of the records' coordination fields
    perception: Perception
    fuel_now: np.ndarray | None = None  # the gauges when an event last closed (the oracle's)

    @classmethod
    def create(cls, cfg: TrialConfig, ids: list[int], generators: list[np.random.Generator],
               thresholds: object | None = None) -> "RobotBatch":
        n = len(ids)
        fw = cfg.learner_fuel_weight
        records = np.zeros(n, dtype=MEMORY)
        records["tr_other"] = -1
        batch = cls(ids=np.asarray(ids, dtype=np.int64), streams=UniformStreams(generators),
                    selectors=[make_selector(cfg, thresholds) for _ in ids],
                    timelines=[Timeline(int(i), cfg.world.dt, fw, cfg.selector) for i in ids],
                    records=records, coord=CoordinationState(records),
                    perception=Perception.empty(n))
        spec = selector_spec(cfg.selector)
        if spec is not None and spec.oracle:  # analysis only: it reads the whole team
            if list(ids) != list(range(cfg.robots)):
                raise ConfigError(f"selector {cfg.selector!r} uses information no robot has "
                                 "(the simulator's timelines): headless runs only")
            for sel in batch.selectors:
                sel.bind(batch)
        return batch

    @property
    def wander_heading(self) -> np.ndarray:
        return self.records["wander_heading"]

    @property
    def memory(self) -> tuple:
        """What the compiled per-robot code reads and updates, as one argument: the
        memory records and the random streams' numbers and read pointers."""
        return (self.records, self.streams.buf, self.streams.ptr)


@njit(cache=True, inline="always")
def near_range2(params, sense_range2):
    """The range (squared, centre to centre) within which :func:`perceive_one` reads every
    robot it senses: the control system's spheres (the avoid and swirl schemas skip an
    obstacle whose rim is beyond both, ``forage.avoid_and_swirl``) or the detector's range,
    whichever is larger, and no more than the sensing range.  The same for every robot of
    a batch: computed once a tick."""
    tp, dp = params[K_TASK][0], params[K_DETECT][0]
    reach = max(tp.avoid_sphere, tp.swirl_sphere) + tp.grip_offset  # avoid_and_swirl's far2
    return min(sense_range2, max(reach * reach, dp.range2))


@njit(cache=True, inline="always")
def contacts_read(r, near2, sense_range2):
    """Which of the robots within ``sense_range2`` (squared) :func:`perceive_one` reads for
    the robot of memory record ``r``, so that a sensor may hand it those and no more and
    give the same numbers (issue 33): every robot within ``near2`` (:func:`near_range2`),
    and also, to the whole sensing range, the robot a running method is in conflict with
    (``methods.advance_one`` reads the level it displays) and, while the aligned EI's
    tracker runs, every robot (``aligned.track_one`` looks for the one it tracks and for
    the robots round it).  Returns (the range squared that holds for every robot, the one
    robot kept to ``sense_range2``, or -1)."""
    if r.tr_phase == aligned.ACTIVE or r.tr_phase == aligned.PASSIVE:
        return sense_range2, -1
    return near2, (r.other if r.method >= 0 else -1)


@njit(cache=True, inline="always")
def perceive_one(i, tick, pose, carrying, home, fuel, puck_offset, puck_mask, robot_offset,
                 robot_mask, robot_ids, robot_signal, memory, params, out):
    """Robot i of the batch, from its own observation row (pose (3,), carrying, home
    offset (2,), fuel, the pucks (K, 2) and robots (L, 2) it senses with their masks,
    ids and signals): wander timer, task, pending collision, method progress (a method
    that completes ends here, ``methods.end_one``).  Writes ``out[...][i]``; returns
    whether a conflict begins (for Python: the selector chooses its method)."""
    records, rand_buf, rand_ptr = memory
    r = records[i]
    tp, dp, mp = params[K_TASK][0], params[K_DETECT][0], params[K_METHOD][0]
    ptr = rand_ptr[i]
    rand_ptr[i] = ptr + wander_one(pose, r, rand_buf[i, ptr], rand_buf[i, ptr + 1], tp)
    state, target, v, w, gx, gy = task_one(pose, carrying, home, puck_offset, puck_mask,
                                           r.wander_heading, tp)
    cs_v, cs_w = control_one(pose, state, v, w, gx, gy, r.wander_heading, robot_offset,
                             robot_mask, tp)
    pending, other, ox, oy = detect_one(pose, robot_offset, robot_mask, robot_ids, dp)
    # the aligned EI's view of the robot met (a no-op unless the selector armed it)
    track_one(tick, robot_offset, robot_mask, robot_ids, r, dp.range2, mp.clear_ticks,
              mp.max_ticks, mp.restart)
    done = advance_one(tick, pose, fuel, robot_mask, robot_ids, robot_signal, pending, r, mp)
    out[P_STATE][i], out[P_TARGET][i], out[P_V][i], out[P_W][i] = state, target, v, w
    out[P_CSV][i], out[P_CSW][i] = cs_v, cs_w
    out[P_WITH][i], out[P_OFFSET][i, 0], out[P_OFFSET][i, 1] = other, ox, oy
    starts = pending and (r.method < 0 or done) and fuel > 0.0
    # a method done with the conflict still pending: under the paper's rule the event goes
    # on (Python restarts the manoeuvre, the method still set); otherwise it ends here
    if done and not (starts and mp.restart):
        end_one(r, tick, fuel)
    return starts


@njit(cache=True)
def _perceive(tick, pose, carrying, home, fuel, puck_offset, puck_mask, robot_offset, robot_mask,
              robot_ids, robot_signal, memory, params, out):
    """``perceive_one`` for every robot of an observation batch; returns the number of
    robots who begin a conflict (their indices are in ``out``'s ``starts``)."""
    start_idx = out[P_STARTS]
    n_starts = 0
    for i in range(pose.shape[0]):
        if perceive_one(i, tick, pose[i], carrying[i], home[i], fuel[i], puck_offset[i],
                        puck_mask[i], robot_offset[i], robot_mask[i], robot_ids[i],
                        robot_signal[i], memory, params, out):
            start_idx[n_starts] = i
            n_starts += 1
    return n_starts


@njit(cache=True)
def _perceive_values(d, k, l, trues, memory, params, out):
    """``_perceive`` for a batch of one robot, straight from the values of its observation
    message (the layout of :mod:`ei_msgs_py.codecs.robot`: the fixed fields, then the K
    pucks' offsets, the L robots' offsets, velocities, signals and ids; every mask all
    true, ``trues``): the same ``perceive_one`` on views of the same numbers, so the same
    result as ``_perceive`` on :func:`~ei_msgs_py.codecs.decode_observation`'s batch,
    without building it.  Returns the number of robots who begin a conflict (0 or 1)."""
    a = OBS_HEAD
    puck = d[a:a + 2 * k].reshape((k, 2))
    a += 2 * k
    roff = d[a:a + 2 * l].reshape((l, 2))
    a += 4 * l  # the robots' velocities: not perceived
    rsig = d[a:a + l]
    rids = d[a + l:a + 2 * l].astype(np.int64)
    if perceive_one(0, np.int64(d[OBS_TICK]), d[OBS_POSE:OBS_POSE + 3], d[OBS_CARRYING] != 0.0,
                    d[OBS_HOME:OBS_HOME + 2], d[OBS_FUEL], puck, trues[:k], roff, trues[:l], rids,
                    rsig, memory, params, out):
        out[P_STARTS][0] = 0
        return 1
    return 0


class Controller:
    def __init__(self, cfg: TrialConfig):
        self.cfg = cfg
        self.mp = as_record(MethodParams.from_config(cfg.world, cfg.robot))
        params = {K_TASK: as_record(TaskParams.from_config(cfg.world, cfg.robot)),
                  K_DETECT: as_record(DetectParams.from_config(cfg.robot)), K_METHOD: self.mp}
        self.params = tuple(params[k] for k in sorted(params))
        spec = selector_spec(cfg.selector)
        self.tracks = bool(spec is not None and spec.tracks)  # arm the aligned EI's tracker
        self._trues = np.ones(0, dtype=np.bool_)  # step_values' masks, grown as needed
        self._one = np.arange(1)

    def step_values(self, d: np.ndarray, k: int, l: int, rb: RobotBatch,
                    out: Command) -> tuple[Command, list[ConflictEvent]]:
        """:meth:`step` for a batch of one robot given the checked values of its observation
        message (:func:`ei_msgs_py.codecs.observation_values`: ``d``, K pucks and L robots
        seen), the command written into ``out`` (a batch of one, reused): what a robot node
        runs each tick, the same command and events as ``step`` on the decoded batch at a
        fraction of its cost in Python (no batch built, two compiled calls)."""
        if self._trues.size < max(k, l):
            self._trues = np.ones(max(k, l, 2 * self._trues.size), dtype=np.bool_)
        rb.streams.ensure(KERNEL_DRAWS)
        n_starts = _perceive_values(d, k, l, self._trues, rb.memory, self.params,
                                    rb.perception.arrays)
        pose, fuel = d[OBS_POSE:OBS_POSE + 3].reshape(1, 3), d[OBS_FUEL:OBS_FUEL + 1]
        closed = self.handle_events(int(d[OBS_TICK]), pose, fuel, rb, n_starts) if n_starts else []
        return self.command(pose, fuel, rb, out, self._one), closed

    def step(self, obs: Observation, rb: RobotBatch) -> tuple[Command, list[ConflictEvent]]:
        """This tick's command for every robot of the batch, and the events it closed."""
        rb.streams.ensure(KERNEL_DRAWS)
        n_starts = _perceive(
            obs.tick, obs.pose, obs.carrying, obs.home, obs.fuel, obs.puck_offset, obs.puck_mask,
            obs.robot_offset, obs.robot_mask, obs.robot_ids, obs.robot_signal, rb.memory,
            self.params, rb.perception.arrays)
        closed = self.handle_events(obs.tick, obs.pose, obs.fuel, rb, n_starts)
        return self.command(obs.pose, obs.fuel, rb), closed

    def handle_events(self, tick: int, pose: np.ndarray, fuel: np.ndarray, rb: RobotBatch,
                      n_starts: int) -> list[ConflictEvent]:
        """Python, only where a conflict begins: the robot closes its previous event (the
        selector learns from it), chooses a method and begins it.  Returns the closed
        events."""
        closed: list[ConflictEvent] = []
        pc = rb.perception
        for i in pc.starts[:n_starts].tolist():
            if rb.coord.method[i] != NO_METHOD:  # done with the conflict pending: same event
                self._restart(tick, pose, rb, i, int(pc.conflict_with[i]), pc.conflict_offset[i])
                continue
            ev = self._begin_conflict(tick, pose, fuel, rb, i, int(pc.conflict_with[i]),
                                      pc.conflict_offset[i])
            if ev is not None:
                closed.append(ev)
        return closed

    def _restart(self, tick: int, pose: np.ndarray, rb: RobotBatch, i: int, other: int,
                 offset: np.ndarray) -> None:
        """Robot i's method finished (or timed out) with a conflict still pending: the
        event goes on and the method's manoeuvre begins again, against the robot now in
        the way (``robot.event_end = "resolved"``)."""
        streams = rb.streams
        method = Method(int(rb.coord.method[i]))
        begin(rb.coord, i, method, tick, pose, other, offset, self.cfg.robot,
              lambda: streams.one(i), restart=True)

    def command(self, pose: np.ndarray, fuel: np.ndarray, rb: RobotBatch,
                out: Command | None = None, robots: np.ndarray | None = None) -> Command:
        """The commands: the method's where coordinating, the task's elsewhere; written
        into ``out`` if given (a loop that consumes each command at once reuses one), for
        the robots indexed by ``robots`` (default: all).  The selectors' draws
        (``UniformStreams.one``) always leave a number for this kernel."""
        pc = rb.perception
        n = pose.shape[0]
        cmd = Command.zeros(n) if out is None else out
        command_kernel(pose, fuel, pc.state, pc.v, pc.w, pc.cs_v, pc.cs_w, pc.target, rb.records,
                       rb.streams.buf,
                       rb.streams.ptr, self.mp, cmd.arrays, np.arange(n) if robots is None else robots)
        return cmd

    def _begin_conflict(self, tick: int, pose: np.ndarray, fuel: np.ndarray, rb: RobotBatch,
                        i: int, other: int, offset: np.ndarray) -> ConflictEvent | None:
        """Close robot i's previous event (the selector learns from it), choose, begin."""
        tl, sel = rb.timelines[i], rb.selectors[i]
        _settle(tl, rb.coord, i)
        ev = tl.start(tick, other, float(fuel[i]))
        if ev is not None:
            self._observe(rb, i, ev, tick, fuel)
        streams = rb.streams

        def draw() -> float:
            return streams.one(i)

        method: Method = sel.choose(draw, tick, tl)
        tl.current.method = method
        begin(rb.coord, i, method, tick, pose, other, offset, self.cfg.robot, draw)
        if self.tracks:
            aligned.arm(rb.records, i, other, tick)
        return ev

    def _observe(self, rb: RobotBatch, i: int, ev: ConflictEvent, tick: int,
                 fuel: np.ndarray) -> None:
        """Robot i's event ``ev`` closed at ``tick``: its selector learns from it (a
        selector that tracks the robot met gets the tracker's estimate first)."""
        if self.tracks:
            ev.other_ei_estimate = aligned.estimate(rb.records[i], tick)
            rb.fuel_now = fuel
        rb.selectors[i].observe(ev)

    def finish(self, tick: int, fuel: np.ndarray, rb: RobotBatch) -> list[ConflictEvent]:
        """The trial ends at ``tick`` (``fuel``: the robots' gauges then): close every
        robot's last event."""
        closed = []
        for i, tl in enumerate(rb.timelines):
            _settle(tl, rb.coord, i)
            ev = tl.finish(tick, float(fuel[i]), int(rb.coord.timeouts[i]))
            if ev is not None:
                self._observe(rb, i, ev, tick, fuel)
                closed.append(ev)
        return closed


def _settle(tl: Timeline, st: CoordinationState, i: int) -> None:
    """Tell robot i's timeline where its active interval ended, if it ended (in compiled
    code: the method completed, ``methods.end_one``, or the conflict cleared under
    ``robot.active_until = "clear"``) since the timeline last heard of it."""
    if tl.active and (st.method[i] == NO_METHOD or not st.active_open[i]):
        tl.end_active(int(st.ended_tick[i]), float(st.ended_fuel[i]), int(st.timeouts[i]))
