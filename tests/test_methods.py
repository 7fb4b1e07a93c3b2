"""Each coordination method runs until its own completion condition."""

import math

import numpy as np
import pytest

from dataclasses import replace

from ei_coordination.config import RobotConfig, WorldConfig, world_config
from ei_coordination.methods.core import CoordinationState, MethodParams, advance_one, begin, command_kernel
from ei_coordination.params import as_record
from ei_msgs_py.records import Command, Method

from support.helpers import observation, polar

RC, WC = RobotConfig(), WorldConfig()
P = MethodParams.from_config(WC, RC)  # the default: the TeamBots world
SOLVER = world_config("solver")
P_SOLVER = MethodParams.from_config(SOLVER.world, SOLVER.robot)


class Run:
    """Robot 0 coordinating against robot 1; the test says what it sees each tick."""

    def __init__(self, method, u=0.5, tick=100, params=P):
        self.params = params
        self.st = CoordinationState.create(1)
        self.tick = tick
        obs = observation(tick=tick, robots=[(1, *polar(0.6, 0), 0.0)])
        begin(self.st, 0, method, tick, obs.pose, 1, obs.robot_offset[0, 0], RC, lambda: u)

    def advance(self, pending=True, other_signal=0.0, pose=(1.0, 1.0, 0.0), fuel=100.0):
        self.tick += 1
        robots = [(1, *polar(0.6, 0), other_signal)]
        obs = observation(tick=self.tick, pose=pose, robots=robots, fuel=fuel)
        st = self.st
        return advance_one(obs.tick, obs.pose[0], obs.fuel[0], obs.robot_mask[0], obs.robot_ids[0],
                           obs.robot_signal[0], pending, st.records[0], as_record(self.params)[0])

    def command(self, pose=(1.0, 1.0, 0.0), task_state=0):
        st = self.st
        buf, ptr = np.full((1, 4), 0.5), np.zeros(1, dtype=np.int64)
        out = Command.zeros(1)
        command_kernel(np.array([pose]), np.array([100.0]), np.array([task_state]), np.array([0.3]),
                       np.array([0.0]), np.array([0.3]), np.array([0.0]), np.array([0.0]), st.records, buf, ptr, as_record(self.params),
                       out.arrays, np.array([0]))
        return out.v, out.w, out.grasp, out.drop, out.signal


def test_noise_ends_after_clear_ticks_without_a_pending_collision():
    r = Run(Method.NOISE)
    assert not any(r.advance(pending=True) for _ in range(20))
    results = [r.advance(pending=False) for _ in range(RC.clear_ticks)]
    assert results == [False] * (RC.clear_ticks - 1) + [True]
    v, *_ = r.command()
    assert v[0] == WC.max_speed  # keeps going


def test_aggression_lower_level_backs_away_then_is_done():
    r = Run(Method.AGGRESSION, u=0.8)  # level 0.2
    assert r.st.level[0] == pytest.approx(0.2)
    assert not r.advance(other_signal=0.9)
    v, w, _, _, signal = r.command()
    # TeamBots: head straight back (the world's body reverses at once) at the back-off speed
    assert v[0] == pytest.approx(RC.aggression_backoff_speed * WC.max_speed)
    assert abs(w[0]) * WC.dt == pytest.approx(math.pi) and signal[0] == pytest.approx(0.2)
    backoff = max(1, round(RC.aggression_backoff_s / WC.dt))
    results = [r.advance(other_signal=0.9) for _ in range(backoff)]
    assert results == [False] * (backoff - 1) + [True]


def test_aggression_higher_level_goes_on_until_clear():
    r = Run(Method.AGGRESSION, u=0.1)  # level 0.9
    assert not r.advance(other_signal=0.5)
    v, *_ = r.command()
    assert v[0] > 0
    assert [r.advance(pending=False, other_signal=0.5) for _ in range(RC.clear_ticks)][-1]


def test_solver_world_aggression_reverses_in_place():
    r = Run(Method.AGGRESSION, u=0.8, params=P_SOLVER)
    assert not r.advance(other_signal=0.9)
    v, w, *_ = r.command()
    assert v[0] < 0 and w[0] == 0.0


def test_teambots_repel_heads_away_and_the_gripper_stays_armed_while_approaching():
    r = Run(Method.REPEL, u=0.5)  # the other robot is straight ahead (+x): away is pi
    v, w, grasp, *_ = r.command(task_state=1)  # Task.APPROACH
    assert v[0] == pytest.approx(WC.max_speed) and abs(w[0]) * WC.dt == pytest.approx(math.pi)
    assert grasp[0]
    r = Run(Method.REPEL, u=0.5, params=P_SOLVER)
    assert not r.command(task_state=1)[2][0]  # the solver world grasps only in GRASP


def test_repel_moves_away_its_drawn_distance():
    r = Run(Method.REPEL, u=0.5, params=P_SOLVER)  # the other robot is straight ahead (+x)
    target = RC.repel_min_distance + 0.5 * (RC.repel_max_distance - RC.repel_min_distance)
    assert r.st.repel_target[0] == pytest.approx(target)
    v, w, *_ = r.command()
    assert v[0] < 0 and w[0] == pytest.approx(0.0)  # backs straight away
    assert not r.advance(pose=(1.0 - 0.5 * target, 1.0, 0.0))
    assert r.advance(pose=(1.0 - target, 1.0, 0.0))


def test_every_method_gives_up_after_max_coordination_time():
    for m in Method:
        r = Run(m, u=0.99)
        ticks = [r.advance(pending=True, other_signal=0.0) for _ in range(P.max_ticks)]
        assert ticks[-1] and not any(ticks[:-1]), m


def test_running_out_of_fuel_ends_the_method():
    r = Run(Method.NOISE)
    assert r.advance(pending=True, fuel=0.0)


def test_a_completed_method_ends_the_active_interval_where_it_completed():
    """The method completes in compiled code; the robot's timeline learns of it at the
    next conflict, with the tick and fuel gauge of the completion, not of the telling."""
    from ei_coordination.config import TrialConfig
    from ei_coordination.controller import Controller, RobotBatch

    cfg = TrialConfig(robots=2, selector="noise")
    ctrl = Controller(cfg)
    rb = RobotBatch.create(cfg, [0], [np.random.default_rng(3)])
    ahead = [(1, *polar(0.55, 0), 0.0)]

    def step(tick, robots, fuel):
        return ctrl.step(observation(tick=tick, robots=robots, fuel=fuel), rb)[1]

    assert step(100, ahead, 90.0) == []  # the conflict begins: Noise
    assert rb.coord.method[0] == Method.NOISE
    tick, fuel = 101, 90.0
    while rb.coord.method[0] == Method.NOISE:  # clear: Noise completes after clear_ticks
        fuel -= 0.5
        assert step(tick, [], fuel) == []
        tick += 1
    completed, fuel_then = tick - 1, fuel
    assert completed == 100 + RC.clear_ticks
    for t in range(tick, tick + 20):  # the passive interval, nothing to tell
        assert step(t, [], fuel_then - 5.0) == []
    (ev,) = step(tick + 20, ahead, fuel_then - 5.0)  # the next conflict closes the first event
    assert (ev.start_tick, ev.active_end_tick, ev.next_start_tick) == (100, completed, tick + 20)
    assert ev.fuel == pytest.approx(90.0 - fuel_then)
    assert ev.ei == pytest.approx((ev.i_active + ev.c) / (ev.i_active + ev.i_passive))


def _controller(world: str, selector: str = "repel", **robot):
    from ei_coordination.controller import Controller, RobotBatch

    cfg = replace(world_config(world), robots=2, selector=selector)
    cfg = replace(cfg, robot=replace(cfg.robot, **robot))
    return cfg, Controller(cfg), RobotBatch.create(cfg, [0], [np.random.default_rng(3)])


def test_a_method_that_times_out_with_the_conflict_pending_stays_in_the_same_event():
    """``robot.event_end = "resolved"`` (the rule of 2026-12-20 to 2026-12-23): Repel cannot
    move (the robot is held where it is) and reaches its timeout while the other robot is
    still in the way: the manoeuvre restarts, the event goes on; it ends only when the
    method has finished with no conflict pending, and the next conflict closes it."""
    cfg, ctrl, rb = _controller("teambots", event_end="resolved")
    limit = round(cfg.robot.max_coordination_s / cfg.world.dt)
    ahead = [(1, *polar(0.5, 0), 0.0)]

    def step(tick, robots):
        return ctrl.step(observation(tick=tick, robots=robots), rb)[1]

    assert step(100, ahead) == []
    for t in range(101, 100 + 2 * limit + 1):  # two timeouts, the conflict pending throughout
        assert step(t, ahead) == []
        assert rb.coord.method[0] == Method.REPEL and rb.timelines[0].active
    assert rb.coord.timeouts[0] == 2 and rb.coord.start_tick[0] == 100 + 2 * limit
    t = 100 + 2 * limit + 1
    while rb.coord.method[0] != -1:  # clear now: the third run times out with nothing pending
        assert step(t, []) == []
        t += 1
    ended = t - 1
    assert ended == 100 + 3 * limit
    (ev,) = step(t + 10, ahead)
    assert (ev.start_tick, ev.active_end_tick, ev.next_start_tick) == (100, ended, t + 10)
    assert ev.timeouts == 3 and ev.method == Method.REPEL


def test_in_the_direct_world_a_timeout_ends_the_event_and_the_next_begins_at_once():
    """``robot.event_end = "timeout"`` (the world of 2026-12-18): the same jam is a run
    of events with no passive interval between them, each of EI exactly 1."""
    cfg, ctrl, rb = _controller("direct")
    limit = round(cfg.robot.max_coordination_s / cfg.world.dt)
    ahead = [(1, *polar(0.6, 0), 0.0)]
    closed = []
    for t in range(100, 100 + 2 * limit + 1):
        closed += ctrl.step(observation(tick=t, robots=ahead), rb)[1]
    assert [(e.start_tick, e.active_end_tick, e.next_start_tick, e.timeouts) for e in closed] == [
        (100, 100 + limit, 100 + limit, 1), (100 + limit, 100 + 2 * limit, 100 + 2 * limit, 1)]
    assert all(e.ei == 1.0 for e in closed)
