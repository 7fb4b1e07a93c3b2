"""TeamBots' world model (``world.model = "teambots"``, ei_sim.world.teambots.TeamBotsWorld):
robots moved in index order with cancelled moves and clamping walls, a turret and a body
that reverses, pushed and running pucks, the capture-point gripper, home delivery."""

import math

import numpy as np
import pytest

from ei_msgs_py.records import Command
from ei_sim.world.teambots import TeamBotsWorld
from ei_sim.world.solver import PuckState

from support.helpers import empty_world


def tb_world(n_robots=1, pucks=(0, 0), seed=0, **overrides) -> TeamBotsWorld:
    w = empty_world(n_robots, pucks=pucks, seed=seed, world="teambots", **overrides)
    assert isinstance(w, TeamBotsWorld)
    return w


def drive(world, v=0.0, w=0.0, grasp=False, drop=False, ticks=1):
    for _ in range(ticks):
        cmd = Command.zeros(world.n)
        cmd.v[:], cmd.w[:], cmd.grasp[:], cmd.drop[:] = v, w, grasp, drop
        world.step(cmd)


def step_size(world) -> float:
    return world.cfg.max_speed * world.cfg.dt


# -- robots -------------------------------------------------------------------------


@pytest.mark.parametrize("extra_gap_steps, steps0, steps1", [
    (0.0, 12, 12),  # gap 1.0: 12 steps each, then 2R + 0.01832 is left, less than one step
    (0.5, 13, 12),  # half a step more: robot 0 (first in the order) takes a 13th step, robot 1 cannot
])
def test_head_on_robots_stop_within_one_step_of_2r_and_stay(extra_gap_steps, steps0, steps1):
    w = tb_world(2)
    R, s = w.cfg.robot_radius, step_size(w)
    x0, x1, y = 1.0, 2.0 + extra_gap_steps * s, 2.5
    w.place_robot(0, x0, y, 0.0)
    w.place_robot(1, x1, y, math.pi)
    # the index-order rule in closed form: while a full exchange fits, both step; then
    # robot 0 steps once more iff what is left over 2R is at least one step
    free = (x1 - x0) - 2 * R
    k = int(free // (2 * s))
    extra0 = int(free - 2 * k * s >= s)
    assert (k + extra0, k) == (steps0, steps1)
    drive(w, v=w.cfg.max_speed, ticks=20)
    assert w.robot_pos[0, 0] == pytest.approx(x0 + steps0 * s, abs=1e-9)
    assert w.robot_pos[1, 0] == pytest.approx(x1 - steps1 * s, abs=1e-9)
    assert w.robot_pos[:, 1] == pytest.approx([y, y], abs=1e-9)
    gap = w.robot_pos[1, 0] - w.robot_pos[0, 0]
    assert 2 * R <= gap < 2 * R + s
    frozen = w.robot_pose.copy()
    for _ in range(20):
        drive(w, v=w.cfg.max_speed)
        assert np.array_equal(w.robot_pose, frozen)


@pytest.mark.parametrize("theta, axis, wall", [
    (0.0, 0, "high"), (math.pi, 0, "low"), (math.pi / 2, 1, "high"), (-math.pi / 2, 1, "low")])
def test_robot_driving_into_a_wall_stops_exactly_r_from_it(theta, axis, wall):
    w = tb_world(1)
    R, s, a = w.cfg.robot_radius, step_size(w), w.cfg.arena_size
    end = a - R if wall == "high" else R
    sign = 1.0 if wall == "high" else -1.0
    start = np.array([2.5, 2.5])
    start[axis] = end - sign * 0.1  # 0.1 m from the stop: 4 full steps, then the clamp
    w.place_robot(0, start[0], start[1], theta)
    drive(w, v=w.cfg.max_speed, ticks=4)
    assert w.robot_pos[0, axis] == pytest.approx(start[axis] + sign * 4 * s, abs=1e-12)
    drive(w, v=w.cfg.max_speed)
    assert w.robot_pos[0, axis] == pytest.approx(end, abs=1e-12)
    assert w.robot_pos[0, 1 - axis] == pytest.approx(2.5, abs=1e-12)
    for _ in range(20):
        drive(w, v=w.cfg.max_speed)
        assert w.robot_pos[0, axis] == pytest.approx(end, abs=1e-12)
        assert w.robot_pos[0, 1 - axis] == pytest.approx(2.5, abs=1e-12)


@pytest.mark.parametrize("want_deg, reverse", [(135.0, True), (-135.0, True), (80.0, False)])
def test_heading_more_than_90_deg_off_the_body_drives_in_reverse_at_once(want_deg, reverse):
    w = tb_world(1)
    s, limit = step_size(w), w.cfg.max_turn_rate * w.cfg.dt
    x, y = 2.5, 3.5
    w.place_robot(0, x, y, 0.0)
    want = math.radians(want_deg)
    drive(w, v=w.cfg.max_speed, w=want / w.cfg.dt)  # w: the turn that faces `want` in one period
    turn = math.copysign(limit, want)
    # the turret turns toward the wanted heading by max_turn_rate * dt
    assert w.robot_theta[0] == pytest.approx(turn, abs=1e-12)
    # the body turns by as much toward the wanted heading or, reversing, toward its opposite
    body = -turn if reverse else turn
    assert w.body_heading[0] == pytest.approx(body, abs=1e-12)
    step = -s if reverse else s
    assert w.robot_pos[0, 0] == pytest.approx(x + step * math.cos(body), abs=1e-12)
    assert w.robot_pos[0, 1] == pytest.approx(y + step * math.sin(body), abs=1e-12)
    if reverse:  # backwards along the body: x decreased although the turret looks ahead-left/right
        assert w.robot_pos[0, 0] < x


# -- pucks --------------------------------------------------------------------------


def push_run(ticks=40, gap=0.03):
    w = tb_world(1, pucks=(1, 0))
    R = w.cfg.robot_radius
    w.place_robot(0, 1.5, 2.5, 0.0)
    w.place_puck(0, 1.5 + R + gap, 2.5)
    trail = []
    for _ in range(ticks):
        drive(w, v=w.cfg.max_speed)
        trail.append((w.robot_pos[0].copy(), w.puck_pos[0].copy()))
    return w, trail


def test_robot_pushes_a_stationary_puck_ahead_of_it():
    w, trail = push_run()
    s = step_size(w)
    robot, puck = trail[-1]
    assert robot[0] == pytest.approx(1.5 + 40 * s, abs=1e-9)  # the puck does not slow the robot
    # the puck moved forward by about the robot's travel less the initial gap
    assert puck[0] - (1.5 + w.cfg.robot_radius + 0.03) == pytest.approx(40 * s - 0.03, abs=0.06)
    # in front of the robot, on its line
    assert puck[0] > robot[0] and puck[1] == pytest.approx(2.5, abs=1e-9)
    # once pushed, it keeps the robot's pace: over the last 20 ticks it travels as far
    (r_a, p_a), (r_b, p_b) = trail[19], trail[-1]
    assert p_b[0] - p_a[0] == pytest.approx(r_b[0] - r_a[0], abs=1e-3)
    assert w.puck_state[0] == PuckState.FREE


def test_pushed_puck_centre_sits_about_r_from_the_robot_centre():
    w, trail = push_run()
    R = w.cfg.robot_radius
    for robot, puck in trail[10:]:  # once the push has settled
        d = puck - robot
        assert R - 0.02 <= math.hypot(d[0], d[1]) <= R + 0.01
        assert d[0] > 0.0


def lone_moving_puck(x=2.5, y=2.5):
    w = tb_world(1, pucks=(0, 1))
    w.place_robot(0, 0.5, 4.5, 0.0)  # far from the puck
    w.place_puck(0, x, y)
    return w


def test_moving_puck_runs_at_puck_speed_along_its_heading():
    w = lone_moving_puck()
    assert w.cfg.puck_speed == 0.61
    h = float(w.puck_heading[0])
    start = w.puck_pos[0].copy()
    drive(w, ticks=4)
    d = w.puck_pos[0] - start
    assert math.hypot(d[0], d[1]) == pytest.approx(4 * 0.61 * w.cfg.dt, abs=1e-9)
    assert math.atan2(d[1], d[0]) == pytest.approx(h, abs=1e-9)
    assert w.puck_heading[0] == h


def test_moving_puck_takes_a_new_heading_exactly_every_5_s():
    w = lone_moving_puck()
    assert w.cfg.puck_turn_interval_s == 5.0 and w.cfg.dt == 0.1
    headings = [float(w.puck_heading[0])]
    for t in range(1, 121):
        drive(w)
        assert w.tick == t
        d = w.puck_pos[0] - (2.5, 2.5)  # one step from the centre along this tick's heading
        assert d == pytest.approx(0.061 * np.array([math.cos(w.puck_heading[0]),
                                                    math.sin(w.puck_heading[0])]), abs=1e-9)
        headings.append(float(w.puck_heading[0]))
        w.place_puck(0, 2.5, 2.5)  # back to the centre: it never touches anything
    changed = [t for t in range(1, 121) if headings[t] != headings[t - 1]]
    assert changed == [50, 100]
    assert all(-math.pi <= h < math.pi for h in headings)


def test_moving_puck_takes_a_new_heading_after_touching_a_wall():
    w = lone_moving_puck()
    r, a = w.cfg.puck_radius, w.cfg.arena_size
    w.place_puck(0, a - r - 0.03, 2.5)
    w.puck_heading[0] = 0.0  # straight into the east wall
    drive(w)
    assert w.puck_heading[0] == 0.0  # it touched during this tick: the new heading comes next
    drive(w)
    assert w.tick == 2 and w.puck_heading[0] != 0.0


def test_moving_puck_takes_a_new_heading_after_touching_a_robot():
    w = lone_moving_puck()
    R = w.cfg.robot_radius
    w.place_robot(0, 2.5, 2.5, 0.0)
    w.place_puck(0, 2.5 + R + 0.03, 2.5)
    w.puck_heading[0] = math.pi  # straight at the robot, which stands still
    drive(w)
    assert w.puck_heading[0] == math.pi
    drive(w)
    assert w.tick == 2 and w.puck_heading[0] != math.pi


def test_moving_puck_in_the_open_keeps_its_heading_between_periods():
    w = lone_moving_puck()
    h = float(w.puck_heading[0])
    drive(w, ticks=2)
    assert w.puck_heading[0] == h


# -- gripper and home ------------------------------------------------------------------


ROBOT = (1.5, 3.5)


def capture_point(w):
    return np.array([ROBOT[0] + w.cfg.robot_radius, ROBOT[1]])  # theta = 0


@pytest.mark.parametrize("offset, taken", [
    ((0.05, 0.0), True), ((0.0, 0.05), True), ((0.0, -0.05), True),
    ((0.07, 0.0), False), ((0.0, 0.07), False), ((0.0, -0.07), False)])
def test_gripper_capture_radius_around_the_point_r_ahead(offset, taken):
    w = tb_world(1, pucks=(1, 0))
    assert w.cfg.gripper_capture_radius == 0.06
    w.place_robot(0, *ROBOT, 0.0)
    p = capture_point(w) + offset
    w.place_puck(0, *p)
    drive(w, grasp=True, ticks=3)
    if taken:
        assert w.carrying[0] == 0 and w.puck_state[0] == PuckState.CARRIED
        assert w.puck_pos[0] == pytest.approx(w.robot_pos[0], abs=1e-12)
    else:
        assert w.carrying[0] == -1 and w.puck_state[0] == PuckState.FREE
        assert w.puck_pos[0] == pytest.approx(p, abs=1e-9)  # untouched: robot at rest
    assert w.robot_pos[0] == pytest.approx(ROBOT, abs=1e-12)


def test_gripper_takes_the_first_free_puck_in_range_not_the_nearest():
    w = tb_world(1, pucks=(3, 0))
    w.place_robot(0, *ROBOT, 0.0)
    c = capture_point(w)
    w.place_puck(0, c[0] + 0.07, c[1])  # out of range
    w.place_puck(1, c[0], c[1] + 0.05)  # in range, first
    w.place_puck(2, c[0], c[1])  # in range, nearest
    drive(w, grasp=True)
    assert w.carrying[0] == 1
    assert list(w.puck_state) == [PuckState.FREE, PuckState.CARRIED, PuckState.FREE]


def carrying_robot():
    w = tb_world(1, pucks=(1, 0))
    w.place_robot(0, *ROBOT, 0.0)
    w.place_puck(0, *capture_point(w))
    drive(w, grasp=True)
    assert w.carrying[0] == 0
    return w


@pytest.mark.parametrize("dist, delivered", [(0.39, True), (0.41, False)])
def test_drop_delivers_only_within_home_radius(dist, delivered):
    w = carrying_robot()
    assert w.cfg.home_radius == 0.4
    ang = math.radians(30.0)
    x, y = w.home[0] + dist * math.cos(ang), w.home[1] + dist * math.sin(ang)
    w.place_robot(0, x, y, 0.0)
    drive(w, drop=True)
    assert w.carrying[0] == -1
    if delivered:
        assert w.delivered == 1 and w.puck_state[0] == PuckState.DELIVERED
        assert (w.deliveries[0].robot, w.deliveries[0].puck) == (0, 0)
    else:
        assert w.delivered == 0 and w.puck_state[0] == PuckState.FREE
        # put down at the gripper point, R ahead (AttractorSim.putDown(gpos))
        assert w.puck_pos[0] == pytest.approx((x + w.cfg.robot_radius, y), abs=1e-6)


# -- determinism --------------------------------------------------------------------


def test_same_seed_same_commands_same_world():
    worlds = [tb_world(6, pucks=(5, 5), seed=11) for _ in range(2)]
    start = worlds[0].robot_pose.copy()
    assert np.array_equal(start, worlds[1].robot_pose)
    rng = np.random.default_rng(123)
    n = 6
    for _ in range(100):
        cmd = Command.zeros(n)
        cmd.v[:] = rng.uniform(0.0, 0.3, n)
        cmd.w[:] = rng.uniform(-3.0, 3.0, n)
        cmd.grasp[:] = rng.random(n) < 0.3
        cmd.drop[:] = rng.random(n) < 0.1
        for w in worlds:
            c = Command.zeros(n)
            c.v[:], c.w[:], c.grasp[:], c.drop[:] = cmd.v, cmd.w, cmd.grasp, cmd.drop
            w.step(c)
    a, b = worlds
    assert np.array_equal(a.robot_pose, b.robot_pose)
    assert np.array_equal(a.puck_pos, b.puck_pos)
    assert np.array_equal(a.body_heading, b.body_heading)
    assert np.array_equal(a.puck_heading, b.puck_heading)
    assert np.array_equal(a.puck_state, b.puck_state) and np.array_equal(a.carrying, b.carrying)
    assert not np.array_equal(a.robot_pose, start)  # the run did something
